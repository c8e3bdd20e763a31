#include "segmap/evaluation/roc.hpp"

#include <algorithm>

#include "segmap/common/error.hpp"

namespace segmap::evaluation {

double auc_from_distances(const std::vector<double>& positive, const std::vector<double>& negative) {
  if (positive.empty() || negative.empty()) throw Error("ROC needs at least one positive and one negative pair");
  std::vector<double> neg = negative;
  std::sort(neg.begin(), neg.end());
  // For each positive: negatives strictly farther count 1, equal ones 1/2.
  long double sum = 0;
  for (double p : positive) {
    const auto lo = std::lower_bound(neg.begin(), neg.end(), p);
    const auto hi = std::upper_bound(lo, neg.end(), p);
    sum += static_cast<long double>(neg.end() - hi) + 0.5L * static_cast<long double>(hi - lo);
  }
  return static_cast<double>(sum / (static_cast<long double>(positive.size()) * static_cast<long double>(neg.size())));
}

RocCurve roc_from_distances(const std::vector<double>& positive, const std::vector<double>& negative,
                            std::size_t max_points) {
  RocCurve curve;
  curve.auc = auc_from_distances(positive, negative);
  std::vector<double> pos = positive, neg = negative;
  std::sort(pos.begin(), pos.end());
  std::sort(neg.begin(), neg.end());
  std::vector<double> thresholds;
  thresholds.reserve(pos.size() + neg.size());
  thresholds.insert(thresholds.end(), pos.begin(), pos.end());
  thresholds.insert(thresholds.end(), neg.begin(), neg.end());
  std::sort(thresholds.begin(), thresholds.end());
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
