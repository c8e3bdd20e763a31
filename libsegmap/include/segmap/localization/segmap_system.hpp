#pragma once
// The SegMap system of one drive as one component: segmentation and description (Localizer),
// the segment map, localization against it, loop closing with the odometry gate (LoopCloser)
// and its pose graph, and the map update after each optimisation. Scans go in one at a time,
// a plain report per scan comes out.
//
// Two configurations (`mode`):
//   online     every scan is localized against the part of the drive's own map older than the
//              time filter; accepted localizations become loop closures. At finish() the map
//              segments move with the final corrected poses of the scans they were described in,
//              so the saved and exported map is the corrected map; with `correct_map` they also
//              move after every optimisation during the run, so later queries see it.
//   map-query  the first `map_scans` scans build the map from their (trusted) poses; every
//              later scan is a query, localized against the whole map, which it does not change.
//              A map loaded from a file (map_file.hpp) is a map-query map with map_scans 0.
//
// Frames: the map is in the frame of the poses it was built with. Online, a segment described in
// scan k at odometry pose O_k is held at x (the odometry frame) during the run and at
// P_k * O_k^-1 * x after finish(), P_k the pose graph's final estimate of k; with correct_map at
// P_k * O_k^-1 * x throughout, P_k the current estimate.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "segmap/localization/localizer.hpp"
#include "segmap/localization/loop_closer.hpp"
#include "segmap/localization/pose_graph.hpp"
#include "segmap/description/segment_describer.hpp"
#include "segmap/recognition/segment_map.hpp"
#include "segmap/segmentation/pipeline.hpp"

namespace segmap::localization {

struct SegMapSystemConfig {
  std::string mode = "map-query";
  int map_scans = 3000;
  bool correct_map = false;
  segmentation::SegmentationPipelineConfig segmentation;
  LocalizerConfig localizer;
  recognition::SegmentMapConfig map;
  LoopCloserConfig loop_closure;
  PoseGraphConfig pose_graph;

  template <class V>
  void visit(V& v) {
    v.choice("mode", mode, {"map-query", "online"},
             "map-query: map from the first map_scans scans (ground-truth poses), queries from the rest; "
             "online: loop closure with pose-graph correction over the whole drive.");
    v.field("map_scans", map_scans,
            "map-query: scans (after the stride) that build the map (paper: 3000); 0 with a saved map (--map).",
            {0, 100000000});
    v.field("correct_map", correct_map,
            "online: after each pose-graph optimisation, move every map segment with the corrected pose of the "
            "scan it was described in, so that later queries see the corrected map (false: the map stays in "
            "the odometry frame during the run, and closures are measured against it). Either way the map is "
            "corrected once at the end, so the saved map (--save-map) and map.ply are in the corrected frame. "
            "Default false: true gave higher mean position errors in the measured runs (a closure measured "
            "against a map placed by the current estimate is not independent of it; docs/localization.md, "
            "\"The map and the corrections\").");
    v.section("segmentation", segmentation, "Segmentation pipeline.");
    v.section("localizer", localizer, "Retrieval and verification.");
    v.section("map", map, "Segment map.");
    v.section("loop_closure", loop_closure, "Online mode: loop closures.");
    v.section("pose_graph", pose_graph, "Online mode: pose graph.");
  }
};

/// One scan for the system. `T_odom_sensor` is the pose the system uses (map-query map scans:
/// the trusted map poses; queries and online: the drive's odometry). `T_true`, when known, is
/// only used for the report's errors.
struct ScanInput {
  const PointCloud* points = nullptr;
  const std::vector<PointLabel>* labels = nullptr;  ///< may be null or empty
  Pose T_odom_sensor = Pose::Identity();
  double time = 0.0;
  std::size_t frame = 0;
  std::optional<Pose> T_true;
};

enum class ScanRole { kMap, kQuery, kOnline };

struct ScanReport {
  std::size_t index = 0;  ///< scans processed before this one
  std::size_t frame = 0;
  ScanRole role = ScanRole::kOnline;
  LocalizationResult localization;
  /// Accepted at localizer.verification.min_consistent (a map-query may verify lower, see
  /// SegMapSystem's evaluate_down_to; `localization.accepted` is then at that lower threshold).
  bool localized = false;
  /// The scan had no points (a 0-byte file, or no finite return): it enters the local map and the pose
  /// graph like any scan, but is never localized, so that an evaluation does not score it.
  bool empty_scan = false;
  /// Query: T_map_local * odometry when the localizer accepted (also below the threshold), else
  /// the odometry pose. Online: the pose graph's estimate after this scan. Map: the map pose.
  Pose T_world_sensor = Pose::Identity();
  /// Online: pose-graph node of the scan and the closure, if any.
  std::size_t node = 0;
  ClosureOutcome closure;
  std::size_t anchor_frame = 0;  ///< frame of closure.anchor_node (when closure.added or gated)
  std::size_t segments_inserted = 0;  ///< completed segments that entered the map in this scan
  std::size_t segments_moved = 0;     ///< map segments moved by the correction after this scan
  /// With T_true: the estimate's position and rotation error (query: when accepted); online: the
  /// closure's error against the true relative pose (when added, and the anchor's truth is known).
  bool has_error = false;
  double error_m = 0, rotation_error_deg = 0;
  ScanTimings timings;
  double map_update_ms = 0, pose_graph_ms = 0;
  double total_ms() const { return timings.total_ms() + map_update_ms + pose_graph_ms; }
};

class SegMapSystem {
 public:
  /// `describer` must outlive the system. `evaluate_down_to` (map-query): verify queries down to
  /// this many consistent correspondences when below the configured threshold, so that their
  /// estimates can be evaluated (precision-recall curve); `ScanReport::localized` stays at the
  /// threshold (0: verify at the threshold). `prior` (map-query): start from this map instead of
  /// an empty one (a saved map; then map_scans is usually 0). Throws ConfigError on a bad config.
  SegMapSystem(const SegMapSystemConfig& config, description::SegmentDescriber& describer, int evaluate_down_to = 0,
               std::optional<recognition::SegmentMap> prior = std::nullopt);
  ~SegMapSystem();
  SegMapSystem(const SegMapSystem&) = delete;
  SegMapSystem& operator=(const SegMapSystem&) = delete;

  ScanReport process(const ScanInput& scan);
  /// map-query: completes the map (the mapper's remaining tracks); called by the first query
  /// scan if not before. Idempotent.
  void finish_map();
  /// End of the drive: online, optimises pending closures, completes the remaining tracks into
  /// the map and applies the correction; map-query, finish_map(). Idempotent.
  void finish();

  const SegMapSystemConfig& config() const { return config_; }
  bool online() const { return online_; }
  const recognition::SegmentMap& map() const { return map_; }
  /// map-query: the queries' results carry their retrieved map slots (LocalizationResult::retrieved).
  void record_retrieval(bool on) {
    if (query_) query_->record_retrieval(on);
  }
  /// Online: the pose graph and its estimate of every scan processed, in order.
  const LoopCloser& loop_closer() const { return closer_; }
  PoseList poses() const { return closer_.poses(); }
  const PoseList& odometry() const { return closer_.odometry(); }
  /// Completed segments dropped as vehicles by the mapping localizer (map-query) or the drive's.
  std::size_t rejected_vehicles() const;
  /// Clique searches of every verification so far (the drive's or the queries').
  VerificationStats verification_stats() const;
  /// Map segments moved by corrections so far (online with correct_map).
  std::size_t segments_moved() const { return segments_moved_; }
  std::size_t scans() const { return scans_; }

 private:
  std::size_t insert_completed(Localizer& loc, bool correct);
  std::size_t apply_correction();

  SegMapSystemConfig config_;
  description::SegmentDescriber* describer_;
  bool online_;
  recognition::SegmentMap map_;
  std::unique_ptr<Localizer> mapper_;  ///< map-query map scans; online: the drive
  std::unique_ptr<Localizer> query_;   ///< map-query queries
  LoopCloser closer_;
  PoseList placed_;  ///< online: the graph pose each node's map segments are held at
  std::vector<std::optional<Pose>> truth_;
  std::size_t scans_ = 0, segments_moved_ = 0, mapper_rejected_ = 0;
  VerificationStats mapper_verification_;  ///< of the mapper, once released
  bool map_finished_ = false, finished_ = false;
};

}  // namespace segmap::localization
