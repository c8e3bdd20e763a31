#pragma once
// ROC of descriptor distances: a pair is called "same segment" when its descriptor
// distance is at most a threshold. The AUC is the probability that a positive pair is
// closer than a negative one (ties count half), computed exactly by ranking.

#include <cstddef>
#include <vector>

namespace segmap::evaluation {

struct RocPoint {
  double threshold = 0.0;
  double true_positive_rate = 0.0;
  double false_positive_rate = 0.0;
};

struct RocCurve {
  std::vector<RocPoint> points;  ///< from (0, 0) to (1, 1), thresholds ascending
  double auc = 0.0;
};

/// Exact AUC: P(d_pos < d_neg) + 0.5 P(d_pos == d_neg). Throws Error when either set is empty or a
/// distance is not finite (here and in the functions below).
double auc_from_distances(const std::vector<double>& positive, const std::vector<double>& negative);

/// The ROC curve, subsampled to at most `max_points` thresholds (plus both ends).
RocCurve roc_from_distances(const std::vector<double>& positive, const std::vector<double>& negative,
                            std::size_t max_points = 500);

/// The AUC of each group of positives against all negatives (the negatives sorted once):
/// positive i belongs to group[i] < groups. A group without positives has count 0 and AUC NaN.
struct GroupAuc {
  std::size_t count = 0;
  double auc = 0.0;
};
std::vector<GroupAuc> auc_by_group(const std::vector<double>& positive, const std::vector<std::size_t>& group,
                                   std::size_t groups, const std::vector<double>& negative);

}  // namespace segmap::evaluation
