#pragma once
// Retrieval between the segments of two real scans (or two short stretches of scans) with
// known poses: what a descriptor does on a sensor's data, not on the simulator's.
//
//   const auto pairs = parse_scan_pairs(text, "pairs.txt");       // "00 0 5", "00 0-5 15", ...
//   SpanSegments a = segment_span(seq, pair.a, seg_config);        // the deployment pipeline
//   const auto partners = pair_segments_by_centroid(a.centroids, b.centroids, 2.0);
//   rank_in_database(query_descriptor, b_descriptors, partner);    // 1 = the partner is the nearest
//
// A side of a pair is one scan or consecutive scans accumulated in one local map ("0-5"),
// segmented on its own with the given pipeline configuration and placed with the sequence's
// poses. Segments of the two sides correspond when their centroids are mutual nearest
// neighbours within a distance. Each correspondence gives two queries: each segment ranked
// against every segment of the other side by descriptor distance, ties counted against it.

#include <cstddef>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "segmap/io/semantic_classes.hpp"
#include "segmap/recognition/descriptor_index.hpp"
#include "segmap/segmentation/pipeline.hpp"

namespace segmap::io {
class KittiSequence;
}

namespace segmap::evaluation {

/// Frames first..last (inclusive) of one sequence, accumulated in one local map; first == last
/// is a single scan.
struct ScanSpan {
  std::size_t first = 0, last = 0;
  /// "15" or "0-5".
  std::string text() const;
  bool operator==(const ScanSpan& o) const { return first == o.first && last == o.last; }
  bool operator<(const ScanSpan& o) const { return first != o.first ? first < o.first : last < o.last; }
};

struct ScanPair {
  std::string sequence;  ///< e.g. "00"
  ScanSpan a, b;
  std::string text() const { return sequence + " " + a.text() + " " + b.text(); }
};

/// Parses a pair list: one "SEQUENCE A B" a line, A and B a frame ("15") or a range of frames
/// ("0-5"); '#' starts a comment, blank lines are skipped. Throws InputError naming
/// `source`, the line and the problem (missing or extra fields, a frame that is not a number,
/// a range that runs backwards, a pair of a span with itself); an empty list is an error.
std::vector<ScanPair> parse_scan_pairs(const std::string& text, const std::string& source);

/// Every pair of single frames (i < j, ascending) whose sensor positions lie within
/// `max_distance_m` of each other and whose frame numbers differ by at least `min_frame_gap`.
std::vector<ScanPair> scan_pairs_within(const std::string& sequence, const std::vector<std::size_t>& frames,
                                        const std::vector<Eigen::Vector3d>& positions, double max_distance_m,
                                        std::size_t min_frame_gap);

/// The reportable segments of a span after its last scan, in the world frame.
struct SpanSegments {
  ScanSpan span;
  std::vector<segmentation::SegmentSnapshot> segments;
  std::vector<Eigen::Vector3d> centroids;  ///< segments[i].centroid
  std::vector<SegmentClass> classes;       ///< majority class of the labelled points; empty without labels
  Eigen::Vector3d sensor_position = Eigen::Vector3d::Zero();  ///< at the span's last scan
};

/// Runs a fresh segmentation pipeline over the span's frames (de-skewed as the sequence needs,
/// placed with its poses). Throws InputError naming the sequence folder when a frame of the
/// span has no scan or no pose.
SpanSegments segment_span(const io::KittiSequence& seq, const ScanSpan& span,
                          const segmentation::SegmentationPipelineConfig& config, bool with_labels);

/// Index pairs (i in a, j in b) whose centroids are each other's nearest neighbour and lie
/// within `max_distance_m`, ascending in i.
std::vector<std::pair<std::size_t, std::size_t>> pair_segments_by_centroid(const std::vector<Eigen::Vector3d>& a,
                                                                           const std::vector<Eigen::Vector3d>& b,
                                                                           double max_distance_m);

/// 1 + the number of columns of `database` other than `partner` whose L2 distance to `query` is
/// at most the partner's: ties count against the partner, so equal descriptors never score well.
/// A non-finite query or partner distance ranks last (database.cols()).
std::size_t rank_in_database(const Eigen::VectorXf& query, const DescriptorMatrix& database,
                             std::size_t partner);

/// One query of a scan pair: a segment of one side ranked among the other side's segments.
struct PairQuery {
  std::size_t query = 0, partner = 0;  ///< indices into the query's side and the other side
  bool a_to_b = true;                  ///< the query is a segment of side a
  double centroid_distance_m = 0.0;
  std::size_t rank = 0;
  std::size_t candidates = 0;  ///< segments of the other side
};

/// Both directions of every correspondence: descriptors `da` and `db` hold one column per
/// segment of a and of b.
std::vector<PairQuery> rank_pair(const SpanSegments& a, const SpanSegments& b,
                                 const std::vector<std::pair<std::size_t, std::size_t>>& correspondences,
                                 const DescriptorMatrix& da, const DescriptorMatrix& db);

struct RankSummary {
  std::size_t queries = 0;
  double median_rank = 0.0;  ///< NaN without queries
  double top1 = 0.0, top5 = 0.0;  ///< fractions of queries with rank <= 1, <= 5
  double chance_top1 = 0.0;  ///< mean of 1 / candidates: top-1 of a descriptor that ranks at random
};
RankSummary summarize_ranks(const std::vector<PairQuery>& queries);

}  // namespace segmap::evaluation
