#pragma once
// A small synthetic town for end-to-end localization tests: distinct objects (boxes and
// cylinders) along a rectangular road, sampled as surface points, and a sensor that sees
// every object point within its range (no occlusion). Fast to generate and to segment.

#include <random>
#include <vector>

#include "segmap/common/types.hpp"
#include "segmap/segmentation/pipeline.hpp"

namespace segmap::test {

struct SyntheticTown {
  std::vector<Eigen::Vector3f> points;  ///< world frame
  double width = 160, height = 100;     ///< road rectangle [m]

  explicit SyntheticTown(unsigned seed = 1, double spacing = 0.2);
  /// Pose on the road after `s` metres (counter-clockwise from the origin), `lateral` metres
  /// to the left, facing the driving direction (or the opposite with `reverse`).
  Pose road_pose(double s, double lateral = 0.0, bool reverse = false) const;
  double perimeter() const { return 2 * (width + height); }
  /// Points within `range` of the sensor, in the sensor frame.
  PointCloud scan(const Pose& T_w_sensor, double range = 45.0) const;
};

/// Segmentation for SyntheticTown: no ground, coarser voxels and growing radius (the town is
/// sampled every 0.2 m), which keeps the tests fast.
segmentation::SegmentationPipelineConfig synthetic_town_segmentation();

/// Odometry that drifts: each step's motion is scaled, turned by a yaw bias and perturbed.
PoseList drifting_odometry(const PoseList& gt, double scale_error, double yaw_bias_rad_per_step, unsigned seed);

}  // namespace segmap::test
