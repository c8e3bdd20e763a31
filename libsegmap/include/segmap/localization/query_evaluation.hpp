#pragma once
// Evaluation of map-then-query localization the way place-recognition papers report it:
// which queries can be localized at all (revisits), recall over those and over all
// queries, precision, and the precision-recall curve over the acceptance threshold.
//
// Definitions (docs/localization.md, "Evaluation"):
//   revisit query   its true position lies within `revisit_radius_m` (5 m) of a map scan's true
//                   position (3-D distance; also reported for `revisit_radius_paper_m`)
//   heading         the direction of a true velodyne pose's forward (x) axis projected on the ground
//                   plane, the world's x-y plane (KittiSequence::pose_velo: the world is the first
//                   scan's velodyne frame, x forward, y left, z up; in cam0 terms the camera's z axis
//                   on the world's x-z plane)
//   opposite        a revisit query whose heading differs from its nearest map scan's by more than
//                   `opposite_heading_deg` (90 degrees); "same" direction otherwise (exactly 90
//                   included; a forward axis with no ground-plane component has heading 0)
//   estimate        what a method returns for a query, with a score; it is accepted (the query is
//                   "localized") when the score passes the threshold: segment verification accepts
//                   a clique of at least `threshold` consistent correspondences (higher score
//                   accepts), Scan Context a column-shift distance of at most `threshold`
//   correct         an accepted estimate within `correct_within_m` (3 m) of the true position
//   recall_revisit  correct revisit queries / revisit queries
//   recall_revisit_same, recall_revisit_opposite
//                   the same over the revisit queries of one direction (revisit_same + revisit_opposite
//                   = revisit)
//   recall_all      correct queries / all queries
//   precision_Xm    accepted estimates within X m of the truth / accepted estimates (1 m, 3 m)
// An accepted estimate whose error is not finite is counted (`non_finite`) and not localized.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "segmap/common/types.hpp"
#include "segmap/recognition/segment_map.hpp"

namespace segmap::localization {

struct QueryEvaluationConfig {
  double revisit_radius_m = 5.0;
  double revisit_radius_paper_m = 3.0;
  double correct_within_m = 3.0;
  double precise_within_m = 1.0;
  int pr_min_consistent = 3;
  double opposite_heading_deg = 90.0;
  double retrieval_counterpart_m = 2.0;

  template <class V>
  void visit(V& v) {
    v.field("revisit_radius_m", revisit_radius_m,
            "A query is a revisit when its true position is within this of a map scan's true position [m].",
            {0.01, 1e6});
    v.field("revisit_radius_paper_m", revisit_radius_paper_m,
            "Second revisit radius, reported next to the first (3 m: the match distance of the LocNet-style "
            "KITTI evaluation, as we read the paper's protocol) [m].",
            {0.01, 1e6});
    v.field("correct_within_m", correct_within_m,
            "An accepted localization within this of the truth is correct: recall counts correct "
            "localizations; precision_<this>m is their fraction of the localizations [m].",
            {0.01, 1e6});
    v.field("precise_within_m", precise_within_m, "The tighter precision figure, precision_<this>m [m].",
            {0.01, 1e6});
    v.field("pr_min_consistent", pr_min_consistent,
            "Lowest verification threshold of the precision-recall curve: queries are verified down to it, "
            "and a query counts as localized at the configured localizer.verification.min_consistent.",
            {3, 10000});
    v.field("opposite_heading_deg", opposite_heading_deg,
            "A revisit query drives the opposite direction when its heading differs from its nearest map "
            "scan's by more than this, else the same direction [deg].",
            {0.0, 180.0});
    v.field("retrieval_counterpart_m", retrieval_counterpart_m,
            "Retrieval recall: a map segment is a query segment's counterpart when its centroid lies within "
            "this of the query segment's centroid placed by the true pose [m].",
            {0.0, 1e6});
  }
};

/// A query's nearest map scan (kd-tree over the map positions).
struct NearestMapScan {
  static constexpr std::size_t kNone = static_cast<std::size_t>(-1);
  std::size_t index = kNone;  ///< into the map positions; kNone without map positions
  double distance_m = 0.0;    ///< +inf without map positions
};
std::vector<NearestMapScan> nearest_map_scans(const std::vector<Eigen::Vector3d>& map_positions,
                                              const std::vector<Eigen::Vector3d>& query_positions);
/// Distance from each query position to the nearest map position (kd-tree); +inf without map positions.
std::vector<double> nearest_distances(const std::vector<Eigen::Vector3d>& map_positions,
                                      const std::vector<Eigen::Vector3d>& query_positions);

/// Heading of a velodyne pose T_w_velo: the angle of its x axis on the world's x-y plane,
/// atan2(y, x) in [-pi, pi] [rad]; 0 when that axis is vertical.
double ground_heading_rad(const Pose& T_w_velo);
/// Difference of two headings, wrapped to [0, 180] [deg].
double heading_difference_deg(double heading_a_rad, double heading_b_rad);

/// Revisit classification of one query against the map (true velodyne poses); the direction is set
/// for every query, and counts only for revisits.
struct QueryRevisit {
  NearestMapScan nearest;
  double heading_difference_deg = 0.0;  ///< to the nearest map scan; 0 without map scans
  bool opposite_direction = false;      ///< heading_difference_deg > config.opposite_heading_deg
};
/// For each query pose, its nearest map scan by position and whether it drives the other way.
std::vector<QueryRevisit> classify_revisits(const PoseList& map_poses, const PoseList& query_poses,
                                            const QueryEvaluationConfig& config);

/// Online revisits: scan i revisits when a scan at least `min_gap_s` older lies within `radius_m`
/// of it (times must not decrease; throws InputError otherwise or on a size mismatch).
std::vector<std::uint8_t> online_revisits(const std::vector<Eigen::Vector3d>& positions,
                                          const std::vector<double>& times, double radius_m, double min_gap_s);

enum class ScoreOrder {
  kHigherAccepts,  ///< accepted when score >= threshold (clique size)
  kLowerAccepts,   ///< accepted when score <= threshold (descriptor distance)
};
bool accepts(ScoreOrder order, double score, double threshold);

struct QueryOutcome {
  double nearest_map_m = 0.0;  ///< true position to the nearest map scan's true position
  bool has_estimate = false;
  double score = 0.0;
  double error_m = 0.0;        ///< position error of the estimate
  double rotation_error_deg = 0.0;  ///< rotation error of the estimate (angle of R_true^-1 R_est)
  bool opposite_direction = false;  ///< heading opposite to the nearest map scan's (QueryRevisit)
};

struct QuerySummary {
  double threshold = 0.0;
  std::size_t queries = 0, revisit = 0, revisit_paper = 0;
  std::size_t localized = 0;                ///< accepted, finite estimates
  std::size_t within_precise = 0, correct = 0;
  std::size_t revisit_correct = 0, revisit_paper_correct = 0;
  std::size_t revisit_same = 0, revisit_opposite = 0;  ///< revisit queries by direction
  std::size_t revisit_same_correct = 0, revisit_opposite_correct = 0;
  std::size_t localized_non_revisit = 0;    ///< accepted estimates of queries that are no revisit
  std::size_t non_finite = 0;               ///< accepted estimates with a non-finite error
  /// NaN where the denominator is 0 (no revisit queries, nothing localized).
  double recall_revisit = 0, recall_revisit_paper = 0, recall_all = 0;
  double recall_revisit_same = 0, recall_revisit_opposite = 0;
  double precision_precise = 0, precision_correct = 0;
  double median_error_m = 0, p90_error_m = 0, median_rotation_error_deg = 0;  ///< of the localized
};

QuerySummary summarize_queries(const std::vector<QueryOutcome>& outcomes, double threshold, ScoreOrder order,
                               const QueryEvaluationConfig& config);

/// One summary per threshold (in the given order).
std::vector<QuerySummary> precision_recall_curve(const std::vector<QueryOutcome>& outcomes,
                                                 const std::vector<double>& thresholds, ScoreOrder order,
                                                 const QueryEvaluationConfig& config);

/// Clique-size thresholds lowest, lowest + 1, ..., largest estimate score + 1 (where nothing is accepted).
std::vector<double> clique_thresholds(const std::vector<QueryOutcome>& outcomes, int lowest);
/// Distance thresholds 0, step, ..., 1 and `configured` (sorted, no duplicates).
std::vector<double> distance_thresholds(double configured, double step = 0.005);

/// CSV header and rows of a curve (method, threshold, counts, precision, recalls; empty cells for NaN).
std::string pr_curve_csv_header(const QueryEvaluationConfig& config);
std::string pr_curve_csv_rows(const std::string& method, const std::vector<QuerySummary>& curve);
/// Retrieval recall: whether retrieval (before verification) put a query segment's true counterpart
/// among its first k candidates, for the k of kRetrievalK.
///   counterpart   a map segment whose centroid lies within `radius_m` of the query segment's centroid
///                 placed by the query's true pose
///   segment recall@k   query segments with a counterpart among their first k retrieved / query segments
///                 with a counterpart in the map
///   scan recall@k      revisit queries with at least `min_consistent` such segments / revisit queries
///                 (what verification needs to find the pose)
inline constexpr std::array<std::size_t, 4> kRetrievalK = {1, 8, 16, 64};
struct RetrievalHits {
  std::size_t segments = 0;          ///< query segments retrieved for
  std::size_t with_counterpart = 0;  ///< of which the map holds a counterpart
  std::array<std::size_t, kRetrievalK.size()> hits{};  ///< of those, a counterpart among the first kRetrievalK[i]
};
/// `true_centroids[s]`: query segment s placed by the true pose in the map's frame; `retrieved[s]`:
/// its retrieved map slots, nearest first. Throws InputError when the sizes differ.
RetrievalHits retrieval_hits(const std::vector<Eigen::Vector3d>& true_centroids,
                             const std::vector<std::vector<std::uint32_t>>& retrieved,
                             const recognition::SegmentMap& map, double radius_m);
/// The `retrieval:` block of summary.yaml over the queries flagged in `revisit`: segment and scan
/// recall at each k up to `knn` (the candidates a segment gets), NaN as null.
std::string retrieval_summary_yaml(const std::vector<RetrievalHits>& queries, const std::vector<std::uint8_t>& revisit,
                                   std::size_t knn, int min_consistent);

/// A one-line YAML flow map of a summary (NaN as null); precision keys are named by the config's
/// distances (precision_1m, precision_3m by default).
std::string query_summary_yaml(const QuerySummary& s, const QueryEvaluationConfig& config);

}  // namespace segmap::localization
