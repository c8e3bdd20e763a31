#pragma once
// A world of axis-aligned boxes on a ground plane, ray cast exactly: a test oracle for the LiDAR
// odometry and de-skewing. A spinning sensor (the project's convention, io/scan_deskew.hpp)
// moves at a constant twist during its revolution when `motion` is given.

#include <optional>
#include <vector>

#include "segmap/common/types.hpp"

namespace segmap::test {

struct Box {
  Eigen::Vector3d lo, hi;
};

struct AnalyticWorld {
  std::vector<Box> boxes;
  bool ground = true;  ///< the plane z = 0

  /// Distance along the unit ray to the first surface, or nullopt within `max_range`.
  std::optional<double> cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double max_range) const;

  /// A street along +x from x = -50 to `length` m: buildings of varying depth, gaps and heights on both
  /// sides (y = +-8..+-20 m), poles and parked boxes, seeded.
  static AnalyticWorld street(double length, unsigned seed);
  /// Two endless flat walls at y = +-6 m and the ground: no structure along x.
  static AnalyticWorld corridor();
};

struct Revolution {
  PointCloud points;              ///< each return in the sensor frame of its own firing instant
  std::vector<float> times;       ///< revolution fraction of each return
  std::vector<Eigen::Vector3d> world;  ///< the world point of each return
};

/// One revolution of a `beams` x `azimuths` sensor (elevations +2 .. -24 deg) whose pose at tau = 0.5 is
/// `T`; with `motion` (M, the sensor's motion over the revolution in its frame) each ray leaves from
/// T * exp((tau - 0.5) log M). Returns beyond `max_range` are dropped; ranges carry Gaussian noise of
/// `noise_m` (seeded by the pose: the same pose gives the same scan); `world` is where each return really is.
Revolution spin(const AnalyticWorld& world, const Pose& T, const std::optional<Pose>& motion, int beams = 64,
                int azimuths = 1024, double max_range = 80.0, double noise_m = 0.02);

}  // namespace segmap::test
