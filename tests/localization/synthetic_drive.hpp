#pragma once
// A small synthetic town for end-to-end localization tests: distinct objects (boxes and
// cylinders) along a rectangular road, sampled as surface points, and a sensor that sees
// every object point within its range (no occlusion). Fast to generate and to segment.

#include <filesystem>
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

/// Writes a KITTI sequence 00 under `root` of a drive around `town` for `laps` perimeters, one scan every
/// `step_m` metres 0.4 s apart, with ground-truth poses (Tr = identity) and, with `odometry`, drifting
/// odometry (0.01, 0.002, seed 3) in odometry/00.txt. Returns the ground truth.
PoseList write_town_drive(const SyntheticTown& town, const std::filesystem::path& root, double laps, double step_m,
                          bool odometry);

}  // namespace segmap::test
