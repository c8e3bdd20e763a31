#include "segmap/evaluation/scan_pairs.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <sstream>

#include "segmap/common/error.hpp"
#include "segmap/common/statistics.hpp"
#include "segmap/io/kitti.hpp"
#include "segmap/io/semantic_classes.hpp"

namespace segmap::evaluation {

std::string ScanSpan::text() const {
  return first == last ? std::to_string(first) : std::to_string(first) + "-" + std::to_string(last);
}

namespace {

bool parse_frame(const std::string& s, std::size_t& out) {
  if (s.empty() || s.size() > 9) return false;
  for (char c : s)
    if (c < '0' || c > '9') return false;
  out = std::stoul(s);
  return true;
}

ScanSpan parse_span(const std::string& field, const std::string& where) {
  const auto dash = field.find('-');
  ScanSpan s;
  const bool ok = dash == std::string::npos
                      ? parse_frame(field, s.first)
                      : parse_frame(field.substr(0, dash), s.first) && parse_frame(field.substr(dash + 1), s.last);
  if (!ok)
    throw InputError(where + ": '" + field + "' is not a frame number or a range of frames FIRST-LAST");
  if (dash == std::string::npos) s.last = s.first;
  if (s.last < s.first) throw InputError(where + ": range " + field + " runs backwards");
  return s;
}

}  // namespace

std::vector<ScanPair> parse_scan_pairs(const std::string& text, const std::string& source) {
  std::vector<ScanPair> out;
  std::istringstream in(text);
  std::string line;
  std::size_t number = 0;
  while (std::getline(in, line)) {
    ++number;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::istringstream fields(line);
    std::vector<std::string> f;
    for (std::string w; fields >> w;) f.push_back(w);
    if (f.empty()) continue;
    const std::string where = source + ":" + std::to_string(number);
    if (f.size() != 3)
      throw InputError(where + ": expected 'SEQUENCE A B' (e.g. '00 0 5' or '00 0-5 15'), found " +
                       std::to_string(f.size()) + " fields");
    ScanPair p;
    p.sequence = f[0];
    p.a = parse_span(f[1], where);
    p.b = parse_span(f[2], where);
    if (p.a == p.b) throw InputError(where + ": a pair of " + f[1] + " with itself");
    out.push_back(p);
  }
  if (out.empty()) throw InputError(source + ": no scan pairs (lines 'SEQUENCE A B')");
  return out;
}

std::vector<ScanPair> scan_pairs_within(const std::string& sequence, const std::vector<std::size_t>& frames,
                                        const std::vector<Eigen::Vector3d>& positions, double max_distance_m,
                                        std::size_t min_frame_gap) {
  if (frames.size() != positions.size()) throw std::invalid_argument("scan_pairs_within: frames and positions differ in size");
  std::vector<ScanPair> out;
  for (std::size_t i = 0; i < frames.size(); ++i)
    for (std::size_t j = i + 1; j < frames.size(); ++j) {
      const std::size_t lo = std::min(frames[i], frames[j]), hi = std::max(frames[i], frames[j]);
      if (hi - lo < min_frame_gap || (positions[i] - positions[j]).norm() > max_distance_m) continue;
      out.push_back({sequence, {lo, lo}, {hi, hi}});
    }
  std::sort(out.begin(), out.end(), [](const ScanPair& x, const ScanPair& y) {
    return x.a.first != y.a.first ? x.a.first < y.a.first : x.b.first < y.b.first;
  });
  return out;
}

SpanSegments segment_span(const io::KittiSequence& seq, const ScanSpan& span,
                          const segmentation::SegmentationPipelineConfig& config, bool with_labels) {
  const auto& frames = seq.frames();
  for (std::size_t f = span.first; f <= span.last; ++f) {
    if (!std::binary_search(frames.begin(), frames.end(), f))
      throw InputError(seq.sequence_dir().string() + ": scan " + std::to_string(f) + " of span " + span.text() +
                       " does not exist (" + seq.scan_path(f).string() + ")");
    if (f >= seq.num_poses())
      throw InputError(seq.poses_path().string() + ": no pose for scan " + std::to_string(f) + " of span " +
                       span.text() + " (" + std::to_string(seq.num_poses()) + " poses)");
  }
  segmentation::SegmentationPipeline pipe(config);
  SpanSegments out;
  out.span = span;
  bool labelled = with_labels;
  for (std::size_t f = span.first; f <= span.last; ++f) {
    const auto scan = seq.read_scan_deskewed(f, with_labels);
    labelled = labelled && !scan.labels.empty();
    pipe.process(scan.points, scan.labels, seq.pose_velo(f), seq.time(f), f);
  }
  out.sensor_position = seq.pose_velo(span.last).translation();
  out.segments = pipe.segments();
  for (const auto& s : out.segments) {
    out.centroids.push_back(s.centroid);
    if (!labelled) continue;
    const int id = majority_semantic_id(s.labels);
    out.classes.push_back(id < 0 ? SegmentClass::kOther : segment_class_of(static_cast<std::uint16_t>(id)));
  }
  return out;
}

std::vector<std::pair<std::size_t, std::size_t>> pair_segments_by_centroid(const std::vector<Eigen::Vector3d>& a,
                                                                           const std::vector<Eigen::Vector3d>& b,
                                                                           double max_distance_m) {
  // Tens to hundreds of segments a side: the quadratic search is cheaper than building a tree.
  auto nearest = [](const Eigen::Vector3d& p, const std::vector<Eigen::Vector3d>& set) {
    std::size_t best = set.size();
    double best_d = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < set.size(); ++i) {
      const double d = (set[i] - p).squaredNorm();
      if (d < best_d) best_d = d, best = i;
    }
    return best;
  };
  std::vector<std::pair<std::size_t, std::size_t>> out;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const std::size_t j = nearest(a[i], b);
    if (j == b.size() || nearest(b[j], a) != i) continue;
    if ((a[i] - b[j]).norm() <= max_distance_m) out.emplace_back(i, j);
  }
  return out;
}

std::size_t rank_in_database(const Eigen::VectorXf& query, const DescriptorMatrix& database,
                             std::size_t partner) {
  const auto n = static_cast<std::size_t>(database.cols());
  if (partner >= n) throw std::invalid_argument("rank_in_database: partner out of range");
  const double dp = (database.col(Eigen::Index(partner)) - query).cast<double>().norm();
  if (!std::isfinite(dp)) return n;
  std::size_t rank = 1;
  for (std::size_t j = 0; j < n; ++j) {
    if (j == partner) continue;
    const double d = (database.col(Eigen::Index(j)) - query).cast<double>().norm();
    // A non-finite distance to another segment counts against the partner too.
    if (!(d > dp)) ++rank;
  }
  return rank;
}

std::vector<PairQuery> rank_pair(const SpanSegments& a, const SpanSegments& b,
                                 const std::vector<std::pair<std::size_t, std::size_t>>& correspondences,
                                 const DescriptorMatrix& da, const DescriptorMatrix& db) {
  if (std::size_t(da.cols()) != a.segments.size() || std::size_t(db.cols()) != b.segments.size() ||
      da.rows() != db.rows())
    throw std::invalid_argument("rank_pair: descriptors do not match the segments");
  std::vector<PairQuery> out;
  out.reserve(2 * correspondences.size());
  for (const auto& [i, j] : correspondences) {
    const double dist = (a.centroids[i] - b.centroids[j]).norm();
    PairQuery q;
    q.centroid_distance_m = dist;
    q.query = i, q.partner = j, q.a_to_b = true, q.candidates = b.segments.size();
    q.rank = rank_in_database(da.col(Eigen::Index(i)), db, j);
    out.push_back(q);
    q.query = j, q.partner = i, q.a_to_b = false, q.candidates = a.segments.size();
    q.rank = rank_in_database(db.col(Eigen::Index(j)), da, i);
    out.push_back(q);
  }
  return out;
}

RankSummary summarize_ranks(const std::vector<PairQuery>& queries) {
  RankSummary s;
  s.queries = queries.size();
  if (queries.empty()) {
    s.median_rank = std::numeric_limits<double>::quiet_NaN();
    return s;
  }
  std::vector<double> ranks;
  for (const auto& q : queries) {
    ranks.push_back(double(q.rank));
    s.top1 += q.rank <= 1;
    s.top5 += q.rank <= 5;
    s.chance_top1 += 1.0 / double(std::max<std::size_t>(1, q.candidates));
  }
  const double n = double(queries.size());
  s.top1 /= n, s.top5 /= n, s.chance_top1 /= n;
  s.median_rank = median(ranks);
  return s;
}

}  // namespace segmap::evaluation
