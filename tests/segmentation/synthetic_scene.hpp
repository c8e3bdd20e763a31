#pragma once
// Synthetic LiDAR scenes for the segmentation tests: an uneven, sloped ground with boxes
// standing on it (cars, walls), sampled like a spinning multi-beam LiDAR with labels.

#include <cstdint>
#include <vector>

#include "segmap/common/types.hpp"

namespace segmap::test {

struct Box {
  Eigen::Vector3d lo, hi;
  std::uint16_t semantic = 10;  // car
  std::uint16_t instance = 0;
};

struct Scene {
  double slope_x = 0.0, slope_y = 0.0;  // dz/dx, dz/dy
  double bump_amplitude = 0.0;          // m, a gentle sinusoidal unevenness
  double bump_wavelength = 20.0;        // m
  std::vector<Box> boxes;
  double ground_z(double x, double y) const;
};

struct SimScan {
  PointCloud points;               // sensor frame
  std::vector<PointLabel> labels;  // road (40) or the box's semantic/instance
};

struct LidarModel {
  int beams = 64;
  int azimuths = 1000;
  double min_elevation_deg = -24.8, max_elevation_deg = 2.0;
  double max_range = 60.0;
  double sensor_height = 1.73;
};

/// Sensor pose level above the ground at (x, y), heading yaw.
Pose sensor_pose(const Scene& scene, double x, double y, double yaw, const LidarModel& lidar);
SimScan simulate(const Scene& scene, const Pose& T_w_sensor, const LidarModel& lidar);

/// A straight road along +x of `length` m with boxes (cars and wall pieces) on both sides.
Scene road_scene(double length, unsigned seed, double slope_x = 0.05, double bump = 0.3);

/// A denser street for timing: facades with gaps on both sides, parked cars, poles and
/// bushes, on a gently sloped uneven road.
Scene street_scene(double length, unsigned seed);

}  // namespace segmap::test
