#pragma once
// Drifting odometry: the true motion between scans, corrupted by slowly varying
// biases (distance scale, heading rate, and 10 % as much pitch and roll rate), so that
// the errors grow with distance like a real wheel/visual odometry. The rates are RMS
// errors over segment_m-long stretches; relative_drift() measures them the same way.

#include <cstdint>

#include "segmap/common/types.hpp"
#include "segmap/sim/config.hpp"

namespace segmap::sim {

/// Odometry poses (same frame as `truth`), equal to truth at the first scan.
PoseList drift_odometry(const PoseList& truth, const OdometryConfig& cfg, std::uint64_t seed);

struct DriftStats {
  std::size_t segments = 0;
  /// RMS over segments of |translation error| / length, in %.
  double translation_pct = 0;
  /// RMS over segments of rotation error angle / length, in deg/m.
  double rotation_deg_per_m = 0;
};

/// KITTI-style relative errors over all segments of length `segment_m` (one starting every
/// `stride` poses), reported as RMS.
DriftStats relative_drift(const PoseList& truth, const PoseList& estimate, double segment_m, std::size_t stride = 10);

}  // namespace segmap::sim
