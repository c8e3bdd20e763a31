#pragma once
// Trajectory error metrics: the KITTI odometry devkit's relative errors over path
// segments of 100, 200, ..., 800 m (every 10th frame as a start, as the devkit does),
// and simple absolute errors.

#include <vector>

#include "segmap/common/types.hpp"

namespace segmap::localization {

struct KittiErrors {
  double translation_percent = 0.0;  ///< mean over all segments of |t_err| / length * 100
  double rotation_deg_per_m = 0.0;   ///< mean of rotation angle / length, degrees per metre
  std::size_t segments = 0;          ///< (start, length) pairs evaluated
  /// Per length (100..800 m): mean errors and counts.
  std::vector<double> lengths_m, translation_percent_by_length, rotation_deg_per_m_by_length;
  std::vector<std::size_t> segments_by_length;
};

/// Devkit errors of `estimate` against `ground_truth` (same frames, same order).
/// `lengths_m` defaults to 100..800 m; `step` is the start-frame stride (devkit: 10).
/// Throws InputError when the sizes differ. Zero segments when the drive is too short.
KittiErrors kitti_errors(const PoseList& ground_truth, const PoseList& estimate,
                         std::vector<double> lengths_m = {}, std::size_t step = 10);

/// Absolute translation error of every pose (after no alignment: both start in the same frame).
std::vector<double> position_errors(const PoseList& ground_truth, const PoseList& estimate);

}  // namespace segmap::localization
