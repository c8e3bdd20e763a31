#include "segmap/evaluation/roc.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <limits>

#include "segmap/common/error.hpp"

namespace segmap::evaluation {

namespace {
// A non-finite distance would compare as neither closer nor farther and score as chance or better.
void require_finite(const std::vector<double>& d, const char* what) {
  for (double x : d)
    if (!std::isfinite(x))
      throw Error(std::string("ROC: a ") + what + " pair has a non-finite descriptor distance (NaN or infinite "
                  "descriptors)");
}

// AUC of the positives against negatives sorted ascending: for each positive, negatives strictly
// farther count 1, equal ones 1/2.
double auc_sorted_negatives(const std::vector<double>& positive, const std::vector<double>& neg) {
  long double sum = 0;
  for (double p : positive) {
    const auto lo = std::lower_bound(neg.begin(), neg.end(), p);
    const auto hi = std::upper_bound(lo, neg.end(), p);
    sum += static_cast<long double>(neg.end() - hi) + 0.5L * static_cast<long double>(hi - lo);
  }
  return static_cast<double>(sum / (static_cast<long double>(positive.size()) * static_cast<long double>(neg.size())));
}
}  // namespace

double auc_from_distances(const std::vector<double>& positive, const std::vector<double>& negative) {
  if (positive.empty() || negative.empty()) throw Error("ROC needs at least one positive and one negative pair");
  require_finite(positive, "positive");
  require_finite(negative, "negative");
  std::vector<double> neg = negative;
  std::sort(neg.begin(), neg.end());
  return auc_sorted_negatives(positive, neg);
}

std::vector<GroupAuc> auc_by_group(const std::vector<double>& positive, const std::vector<std::size_t>& group,
                                   std::size_t groups, const std::vector<double>& negative) {
  if (group.size() != positive.size())
    throw Error("auc_by_group: " + std::to_string(group.size()) + " groups for " + std::to_string(positive.size()) +
                " positives");
  if (negative.empty()) throw Error("ROC needs at least one negative pair");
  require_finite(positive, "positive");
  require_finite(negative, "negative");
  std::vector<double> neg = negative;
  std::sort(neg.begin(), neg.end());
  std::vector<long double> sum(groups, 0.0L);
  std::vector<GroupAuc> out(groups);
  for (std::size_t i = 0; i < positive.size(); ++i) {
    if (group[i] >= groups) throw Error("auc_by_group: group " + std::to_string(group[i]) + " out of range");
    const auto lo = std::lower_bound(neg.begin(), neg.end(), positive[i]);
    const auto hi = std::upper_bound(lo, neg.end(), positive[i]);
    sum[group[i]] += static_cast<long double>(neg.end() - hi) + 0.5L * static_cast<long double>(hi - lo);
    ++out[group[i]].count;
  }
  for (std::size_t g = 0; g < groups; ++g)
    out[g].auc = out[g].count ? static_cast<double>(sum[g] / (static_cast<long double>(out[g].count) *
                                                              static_cast<long double>(neg.size())))
                              : std::numeric_limits<double>::quiet_NaN();
  return out;
}

RocCurve roc_from_distances(const std::vector<double>& positive, const std::vector<double>& negative,
                            std::size_t max_points) {
  if (positive.empty() || negative.empty()) throw Error("ROC needs at least one positive and one negative pair");
  require_finite(positive, "positive");
  require_finite(negative, "negative");
  RocCurve curve;
  std::vector<double> pos = positive, neg = negative;
  std::sort(pos.begin(), pos.end());
  std::sort(neg.begin(), neg.end());  // once: 50 million negatives take seconds to sort
  curve.auc = auc_sorted_negatives(pos, neg);
  std::vector<double> thresholds(pos.size() + neg.size());
  std::merge(pos.begin(), pos.end(), neg.begin(), neg.end(), thresholds.begin());
  thresholds.erase(std::unique(thresholds.begin(), thresholds.end()), thresholds.end());
  const std::size_t step = std::max<std::size_t>(1, thresholds.size() / std::max<std::size_t>(1, max_points));
  curve.points.push_back({thresholds.front() - 1.0, 0.0, 0.0});
  for (std::size_t i = 0; i < thresholds.size(); i += step) {
    const double t = thresholds[i];
    const double tp = double(std::upper_bound(pos.begin(), pos.end(), t) - pos.begin());
    const double fp = double(std::upper_bound(neg.begin(), neg.end(), t) - neg.begin());
    curve.points.push_back({t, tp / double(pos.size()), fp / double(neg.size())});
  }
  curve.points.push_back({thresholds.back(), 1.0, 1.0});
  return curve;
}

}  // namespace segmap::evaluation
