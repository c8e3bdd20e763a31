#include "segmap/localization/query_evaluation.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "segmap/common/error.hpp"
#include "segmap/common/statistics.hpp"
#include "segmap/recognition/centroid_index.hpp"

namespace segmap::localization {

namespace {
double ratio(std::size_t a, std::size_t b) {
  return b ? double(a) / double(b) : std::numeric_limits<double>::quiet_NaN();
}
std::string num(double x, const char* fmt, const char* nan) {
  if (!std::isfinite(x)) return nan;
  char buf[64];
  std::snprintf(buf, sizeof(buf), fmt, x);
  return buf;
}
std::string metres(double m) { return num(m, "%g", "nan") + "m"; }
}  // namespace

std::vector<NearestMapScan> nearest_map_scans(const std::vector<Eigen::Vector3d>& map_positions,
                                              const std::vector<Eigen::Vector3d>& query_positions) {
  recognition::CentroidIndex index;
  std::vector<std::size_t> map_index;  // by index id
  for (std::size_t i = 0; i < map_positions.size(); ++i) {
    const std::uint32_t id = index.add(map_positions[i]);
    if (id >= map_index.size()) map_index.resize(id + 1, NearestMapScan::kNone);
    map_index[id] = i;
  }
  NearestMapScan none;
  none.distance_m = std::numeric_limits<double>::infinity();
  std::vector<NearestMapScan> out(query_positions.size(), none);
  for (std::size_t i = 0; i < query_positions.size(); ++i) {
    std::uint32_t id = 0;
    double d = 0;
    if (index.nearest(query_positions[i], id, d)) out[i] = {map_index[id], d};
  }
  return out;
}

std::vector<double> nearest_distances(const std::vector<Eigen::Vector3d>& map_positions,
                                      const std::vector<Eigen::Vector3d>& query_positions) {
  std::vector<double> out;
  out.reserve(query_positions.size());
  for (const NearestMapScan& n : nearest_map_scans(map_positions, query_positions)) out.push_back(n.distance_m);
  return out;
}

double ground_heading_rad(const Pose& T_w_velo) {
  const Eigen::Vector3d forward = T_w_velo.linear().col(0);
  if (forward.head<2>().squaredNorm() == 0.0) return 0.0;
  return std::atan2(forward.y(), forward.x());
}

double heading_difference_deg(double a, double b) {
  double d = std::fmod(std::abs(a - b), 2 * M_PI);
  if (d > M_PI) d = 2 * M_PI - d;
  return d * 180.0 / M_PI;
}

std::vector<QueryRevisit> classify_revisits(const PoseList& map_poses, const PoseList& query_poses,
                                            const QueryEvaluationConfig& config) {
  std::vector<Eigen::Vector3d> map_pos, query_pos;
  map_pos.reserve(map_poses.size());
  query_pos.reserve(query_poses.size());
  for (const Pose& T : map_poses) map_pos.push_back(T.translation());
  for (const Pose& T : query_poses) query_pos.push_back(T.translation());
  const std::vector<NearestMapScan> nearest = nearest_map_scans(map_pos, query_pos);
  std::vector<QueryRevisit> out(query_poses.size());
  for (std::size_t i = 0; i < query_poses.size(); ++i) {
    QueryRevisit& r = out[i];
    r.nearest = nearest[i];
    if (r.nearest.index == NearestMapScan::kNone) continue;
    r.heading_difference_deg =
        heading_difference_deg(ground_heading_rad(query_poses[i]), ground_heading_rad(map_poses[r.nearest.index]));
    r.opposite_direction = r.heading_difference_deg > config.opposite_heading_deg;
  }
  return out;
}

std::vector<std::uint8_t> online_revisits(const std::vector<Eigen::Vector3d>& positions,
                                          const std::vector<double>& times, double radius_m, double min_gap_s) {
  if (positions.size() != times.size())
    throw InputError("online_revisits: " + std::to_string(positions.size()) + " positions but " +
                     std::to_string(times.size()) + " times");
  std::vector<std::uint8_t> out(positions.size(), 0);
  recognition::CentroidIndex index;
  std::size_t added = 0;  // scans [0, added) are in the index: all at least min_gap_s older than scan i
  for (std::size_t i = 0; i < positions.size(); ++i) {
    if (i > 0 && times[i] < times[i - 1])
      throw InputError("online_revisits: time goes back at scan " + std::to_string(i));
    while (added < i && times[added] <= times[i] - min_gap_s) index.add(positions[added++]);
    std::uint32_t id = 0;
    double d = 0;
    if (index.nearest(positions[i], id, d) && d <= radius_m) out[i] = 1;
  }
  return out;
}

bool accepts(ScoreOrder order, double score, double threshold) {
  return order == ScoreOrder::kHigherAccepts ? score >= threshold : score <= threshold;
}

QuerySummary summarize_queries(const std::vector<QueryOutcome>& outcomes, double threshold, ScoreOrder order,
                               const QueryEvaluationConfig& c) {
  QuerySummary s;
  s.threshold = threshold;
  s.queries = outcomes.size();
  std::vector<double> errors, rotation_errors;
  for (const QueryOutcome& q : outcomes) {
    const bool revisit = q.nearest_map_m <= c.revisit_radius_m;
    const bool revisit_paper = q.nearest_map_m <= c.revisit_radius_paper_m;
    s.revisit += revisit;
    s.revisit_paper += revisit_paper;
    const bool same = revisit && !q.opposite_direction, opposite = revisit && q.opposite_direction;
    s.revisit_same += same;
    s.revisit_opposite += opposite;
    if (!q.has_estimate || !accepts(order, q.score, threshold)) continue;
    if (!std::isfinite(q.error_m)) {
      ++s.non_finite;
      continue;
    }
    ++s.localized;
    errors.push_back(q.error_m);
    if (std::isfinite(q.rotation_error_deg)) rotation_errors.push_back(q.rotation_error_deg);
    if (!revisit) ++s.localized_non_revisit;
    s.within_precise += q.error_m <= c.precise_within_m;
    if (q.error_m <= c.correct_within_m) {
      ++s.correct;
      s.revisit_correct += revisit;
      s.revisit_paper_correct += revisit_paper;
      s.revisit_same_correct += same;
      s.revisit_opposite_correct += opposite;
    }
  }
  s.recall_revisit = ratio(s.revisit_correct, s.revisit);
  s.recall_revisit_paper = ratio(s.revisit_paper_correct, s.revisit_paper);
  s.recall_revisit_same = ratio(s.revisit_same_correct, s.revisit_same);
  s.recall_revisit_opposite = ratio(s.revisit_opposite_correct, s.revisit_opposite);
  s.recall_all = ratio(s.correct, s.queries);
  s.precision_precise = ratio(s.within_precise, s.localized);
  s.precision_correct = ratio(s.correct, s.localized);
  s.median_error_m = median(errors);
  s.p90_error_m = percentile_nearest_rank(errors, 0.9);
  s.median_rotation_error_deg = median(rotation_errors);
  return s;
}

std::vector<QuerySummary> precision_recall_curve(const std::vector<QueryOutcome>& outcomes,
                                                 const std::vector<double>& thresholds, ScoreOrder order,
                                                 const QueryEvaluationConfig& config) {
  std::vector<QuerySummary> out;
  out.reserve(thresholds.size());
  for (double t : thresholds) out.push_back(summarize_queries(outcomes, t, order, config));
  return out;
}

std::vector<double> clique_thresholds(const std::vector<QueryOutcome>& outcomes, int lowest) {
  double top = lowest;
  for (const QueryOutcome& q : outcomes)
    if (q.has_estimate && std::isfinite(q.score)) top = std::max(top, q.score);
  std::vector<double> out;
  for (double t = lowest; t <= std::floor(top) + 1; t += 1) out.push_back(t);
  return out;
}

std::vector<double> distance_thresholds(double configured, double step) {
  if (!(step > 0)) throw ConfigError("distance_thresholds: step must be > 0");
  std::vector<double> out;
  const int n = static_cast<int>(std::lround(1.0 / step));
  for (int i = 0; i <= n; ++i) out.push_back(std::min(1.0, i * step));
  out.push_back(configured);
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end(), [](double a, double b) { return std::abs(a - b) < 1e-12; }),
            out.end());
  return out;
}

std::string pr_curve_csv_header(const QueryEvaluationConfig& c) {
  return "method,threshold,queries,revisit_queries,localized,correct,within_" + metres(c.precise_within_m) +
         ",precision_" + metres(c.precise_within_m) + ",precision_" + metres(c.correct_within_m) +
         ",recall_revisit,recall_revisit_paper,recall_all\n";
}

std::string pr_curve_csv_rows(const std::string& method, const std::vector<QuerySummary>& curve) {
  std::string out;
  for (const QuerySummary& s : curve) {
    char buf[256];
    std::snprintf(buf, sizeof(buf), "%s,%.6g,%zu,%zu,%zu,%zu,%zu,", method.c_str(), s.threshold, s.queries,
                  s.revisit, s.localized, s.correct, s.within_precise);
    out += buf;
    out += num(s.precision_precise, "%.6f", "") + "," + num(s.precision_correct, "%.6f", "") + "," +
           num(s.recall_revisit, "%.6f", "") + "," + num(s.recall_revisit_paper, "%.6f", "") + "," +
           num(s.recall_all, "%.6f", "") + "\n";
  }
  return out;
}

std::string query_summary_yaml(const QuerySummary& s, const QueryEvaluationConfig& c) {
  char buf[512];
  std::snprintf(buf, sizeof(buf),
                "{threshold: %.6g, queries: %zu, revisit_queries: %zu, revisit_queries_paper: %zu, localized: %zu, "
                "correct: %zu, within_precise: %zu, localized_non_revisit: %zu, non_finite_errors: %zu, ",
                s.threshold, s.queries, s.revisit, s.revisit_paper, s.localized, s.correct, s.within_precise,
                s.localized_non_revisit, s.non_finite);
  char split[256];
  std::snprintf(split, sizeof(split),
                "revisit_same: %zu, revisit_opposite: %zu, revisit_same_correct: %zu, revisit_opposite_correct: %zu, ",
                s.revisit_same, s.revisit_opposite, s.revisit_same_correct, s.revisit_opposite_correct);
  return buf + std::string(split) + "recall_revisit: " + num(s.recall_revisit, "%.4f", "null") +
         ", recall_revisit_paper: " + num(s.recall_revisit_paper, "%.4f", "null") +
         ", recall_revisit_same: " + num(s.recall_revisit_same, "%.4f", "null") +
         ", recall_revisit_opposite: " + num(s.recall_revisit_opposite, "%.4f", "null") +
         ", recall_all: " + num(s.recall_all, "%.4f", "null") +
         ", precision_" + metres(c.precise_within_m) + ": " + num(s.precision_precise, "%.4f", "null") +
         ", precision_" + metres(c.correct_within_m) + ": " + num(s.precision_correct, "%.4f", "null") +
         ", median_error_m: " + num(s.median_error_m, "%.3f", "null") +
         ", p90_error_m: " + num(s.p90_error_m, "%.3f", "null") +
         ", median_rotation_error_deg: " + num(s.median_rotation_error_deg, "%.3f", "null") + "}\n";
}

RetrievalHits retrieval_hits(const std::vector<Eigen::Vector3d>& true_centroids,
                             const std::vector<std::vector<std::uint32_t>>& retrieved,
                             const recognition::SegmentMap& map, double radius_m) {
  if (true_centroids.size() != retrieved.size())
    throw InputError("retrieval_hits: " + std::to_string(true_centroids.size()) + " centroids for " +
                     std::to_string(retrieved.size()) + " retrieved lists");
  RetrievalHits h;
  h.segments = retrieved.size();
  for (std::size_t s = 0; s < retrieved.size(); ++s) {
    std::vector<std::uint32_t> near = map.within(true_centroids[s], radius_m);
    if (near.empty()) continue;
    ++h.with_counterpart;
    std::sort(near.begin(), near.end());
    std::size_t rank = retrieved[s].size();  // of the first counterpart retrieved
    for (std::size_t j = 0; j < retrieved[s].size(); ++j)
      if (std::binary_search(near.begin(), near.end(), retrieved[s][j])) {
        rank = j;
        break;
      }
    for (std::size_t i = 0; i < kRetrievalK.size(); ++i) h.hits[i] += rank < kRetrievalK[i] ? 1 : 0;
  }
  return h;
}

std::string retrieval_summary_yaml(const std::vector<RetrievalHits>& queries, const std::vector<std::uint8_t>& revisit,
                                   std::size_t knn, int min_consistent) {
  if (queries.size() != revisit.size())
    throw InputError("retrieval_summary_yaml: " + std::to_string(queries.size()) + " queries, " +
                     std::to_string(revisit.size()) + " revisit flags");
  std::size_t n_revisit = 0, segments = 0, with = 0;
  std::array<std::size_t, kRetrievalK.size()> seg_hits{}, scan_hits{};
  for (std::size_t q = 0; q < queries.size(); ++q) {
    if (!revisit[q]) continue;
    ++n_revisit;
    segments += queries[q].segments;
    with += queries[q].with_counterpart;
    for (std::size_t i = 0; i < kRetrievalK.size(); ++i) {
      seg_hits[i] += queries[q].hits[i];
      scan_hits[i] += queries[q].hits[i] >= static_cast<std::size_t>(min_consistent) ? 1 : 0;
    }
  }
  auto ratio = [](std::size_t a, std::size_t b) {
    return num(b ? double(a) / double(b) : std::numeric_limits<double>::quiet_NaN(), "%.4f", "null");
  };
  std::string out = "retrieval:\n  revisit_queries: " + std::to_string(n_revisit) +
                    "\n  query_segments: " + std::to_string(segments) +
                    "\n  with_counterpart: " + std::to_string(with) +
                    "\n  min_consistent: " + std::to_string(min_consistent) + "\n";
  for (std::size_t i = 0; i < kRetrievalK.size(); ++i) {
    if (kRetrievalK[i] > knn) continue;
    const std::string k = std::to_string(kRetrievalK[i]);
    out += "  segment_recall_k" + k + ": " + ratio(seg_hits[i], with) + "\n  scan_recall_k" + k + ": " +
           ratio(scan_hits[i], n_revisit) + "\n";
  }
  return out;
}

}  // namespace segmap::localization
