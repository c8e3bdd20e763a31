#pragma once
// Segment-based localization of a drive against a segment map.
//
//   scan -> SegmentationPipeline (local map, incremental segments, tracks)
//        -> describe the segments that are new or grew by `describe_growth`
//        -> k nearest map descriptors per local segment (one GEMM)
//        -> consistency graph + maximum clique + Umeyama (+ optional ICP)
//        -> T_map_local: maps the drive's odometry frame onto the map's frame.
//
// Completed tracks are described once more in their final state (the last observation can
// be up to `observation_growth` smaller, which shifts a large segment's centroid by metres)
// and handed out as map segments, so that the caller can build or extend a map with them.
// Tracks that merged into another are not: the survivor holds their points.

#include <algorithm>
#include <cstdint>
#include <future>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include "segmap/description/segment_describer.hpp"
#include "segmap/recognition/geometric_verification.hpp"
#include "segmap/recognition/icp.hpp"
#include "segmap/recognition/segment_map.hpp"
#include "segmap/segmentation/pipeline.hpp"

namespace segmap::localization {

struct LocalizerConfig {
  int knn = 64;
  double describe_growth = 0.1;
  double time_filter_s = 60.0;
  int localize_every_n_scans = 1;
  int min_local_segments = 7;
  bool reject_vehicles = true;
  bool describe_on_worker = true;
  recognition::GeometricVerificationConfig verification;
  recognition::IcpConfig icp;

  template <class V>
  void visit(V& v) {
    v.field("knn", knn, "Map descriptors retrieved per local segment (paper: 64; original code: 25).", {1, 100000});
    v.field("describe_growth", describe_growth,
            "A local segment is described again when it has grown by this fraction since its last description.",
            {0.0, 100.0});
    v.field("time_filter_s", time_filter_s,
            "Loop closure: map segments observed less than this long before the query are not candidates "
            "(original: 60 s).",
            {0.0, 1e9});
    v.field("localize_every_n_scans", localize_every_n_scans, "Attempt a localization every n-th scan.", {1, 100000});
    v.field("min_local_segments", min_local_segments, "Do not attempt a localization with fewer local segments.",
            {1, 100000});
    v.field("reject_vehicles", reject_vehicles,
            "With a describer that classifies (CNN with a semantic head): segments classified as vehicles are "
            "neither queried nor added to the map (paper: 284 of 1341 KITTI 00 segments).");
    v.field("describe_on_worker", describe_on_worker,
            "Describe on a worker thread while the next scan is segmented: a scan's new and grown segments "
            "are described while the caller localizes it and segments the next one, so queries use "
            "descriptors one scan old and completed segments reach the map one scan later. The result does "
            "not depend on timing (same input, same output); false describes in process().");
    v.section("verification", verification, "Geometric verification.");
    v.section("icp", icp, "Optional ICP refinement on segment points (needs map.keep_points).");
  }
};

/// A complete segment ready for the map.
struct DescribedSegment {
  recognition::MapSegment segment;
  Eigen::VectorXf descriptor;
};

struct ScanTimings {
  /// Time on the calling thread; with describe_on_worker, description_ms is the wait for the
  /// worker plus handing work over, and description_worker_ms the worker's own time for the
  /// batch whose results arrived in this scan (it ran beside the caller).
  double segmentation_ms = 0, description_ms = 0, retrieval_ms = 0, verification_ms = 0, icp_ms = 0;
  double description_worker_ms = 0;
  double total_ms() const { return segmentation_ms + description_ms + retrieval_ms + verification_ms + icp_ms; }
  /// Segments described in the batch whose results arrived in this scan (new, grown or completed) and their points.
  std::size_t described_segments = 0, described_points = 0;
};

struct LocalizationResult {
  bool attempted = false;
  bool accepted = false;
  Pose T_map_local = Pose::Identity();  ///< map frame <- this drive's odometry frame
  std::size_t local_segments = 0, candidates = 0, inliers = 0, edges = 0;
  std::size_t clique_size = 0;  ///< largest consistent set, also when below the minimum
  double rms_m = 0.0;
  /// (local segment id, map segment id) of the inliers.
  std::vector<std::pair<std::uint64_t, std::uint64_t>> matches;
  /// Median frame of the matched map segments' described observations.
  std::uint64_t map_anchor_frame = 0;
  bool icp_refined = false;
  /// With Localizer::record_retrieval(true): each query segment's centroid (odometry frame) and the
  /// map slots retrieved for it, nearest first (an evaluation's view of retrieval; empty otherwise).
  struct Retrieved {
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    std::vector<std::uint32_t> map_slots;
  };
  std::vector<Retrieved> retrieved;
};

/// Clique searches of the geometric verification, counted over a run.
struct VerificationStats {
  std::size_t searches = 0;             ///< verifications that ran the clique search
  std::size_t budget_hits = 0;          ///< of which the node budget stopped (best clique so far used)
  std::uint64_t max_nodes = 0;          ///< most nodes one search visited
  VerificationStats& operator+=(const VerificationStats& o) {
    searches += o.searches;
    budget_hits += o.budget_hits;
    max_nodes = std::max(max_nodes, o.max_nodes);
    return *this;
  }
  /// A `verification:` block for summary.yaml.
  std::string yaml() const;
};

class Localizer {
 public:
  /// `describer` must outlive the localizer. `source` tags this drive's segments (ids become
  /// source << 32 | track id). Throws ConfigError on an invalid config.
  Localizer(const LocalizerConfig& config, const segmentation::SegmentationPipelineConfig& segmentation,
            description::SegmentDescriber& describer, std::uint16_t source = 0, bool keep_points = false);

  /// Segments and describes one scan (sensor-frame points, odometry pose).
  const segmentation::ScanResult& process(const PointCloud& points, const std::vector<PointLabel>& labels,
                                          const Pose& T_odom_sensor, double time, std::size_t frame);
  /// Localizes the current local segments against `map`. With `time_filter`, map segments
  /// observed after `query_time - time_filter_s` are excluded (loop closure on one's own map);
  /// with `own_source_only` the filter applies only to this drive's segments (a map shared by
  /// several robots: the others' segments are always candidates).
  LocalizationResult localize(const recognition::SegmentMap& map, double query_time, bool time_filter,
                              bool own_source_only = false);

  /// Completed tracks since the last call, described (their last observation). With
  /// describe_on_worker a track completed in scan t is handed out after the process() of scan t+1.
  std::vector<DescribedSegment> take_completed();
  /// Completes every track still in the local map (end of a drive); waits for the worker.
  void flush();
  /// Waits for the worker's batch and applies it: localize() then uses the descriptors of the
  /// scan just processed (a one-shot query from a single scan needs this; a stream does not).
  void wait_for_descriptions() { collect(); }
  ~Localizer();
  Localizer(const Localizer&) = delete;
  Localizer& operator=(const Localizer&) = delete;

  const ScanTimings& timings() const { return timings_; }
  std::size_t num_local_segments() const { return local_.size(); }
  /// Completed segments dropped as vehicles so far.
  std::size_t rejected_vehicles() const { return rejected_vehicles_; }
  const VerificationStats& verification_stats() const { return verification_stats_; }
  const segmentation::SegmentationPipeline& segmentation() const { return pipeline_; }
  const LocalizerConfig& config() const { return config_; }
  /// Keep every query segment's retrieved map slots in LocalizationResult::retrieved (evaluation).
  void record_retrieval(bool on) { record_retrieval_ = on; }

 private:
  struct LocalSegment {
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    std::size_t described_size = 0;
    Eigen::VectorXf descriptor;
    std::vector<Eigen::Vector3f> points;  ///< latest state (the final one when its track completes)
    std::vector<PointLabel> labels;
    std::size_t frame = 0;
    double time = 0.0;
    int semantic_class = -1;  ///< of the latest description
  };
  /// One batch for the describer: the grown snapshots and the completed tracks' final states.
  struct DescriptionJob {
    std::vector<std::uint32_t> ids;
    std::vector<std::vector<Eigen::Vector3f>> points;
    std::vector<DescribedSegment> completed;
    std::vector<LocalSegment> finals;
    DescriptorMatrix d_snap, d_final;
    std::vector<int> cls_snap, cls_final;
    double ms = 0;
  };
  void add_completed(DescriptionJob& job, const std::vector<segmentation::Track>& tracks);
  void run_job(DescriptionJob& job);
  void apply(DescriptionJob& job);
  /// Waits for the batch on the worker, if any, and applies its results.
  void collect();
  std::uint64_t map_id(std::uint32_t track) const { return (std::uint64_t{source_} << 32) | track; }

  LocalizerConfig config_;
  segmentation::SegmentationPipeline pipeline_;
  description::SegmentDescriber* describer_;
  std::uint16_t source_;
  bool keep_points_;
  bool record_retrieval_ = false;
  std::unordered_map<std::uint32_t, LocalSegment> local_;
  std::vector<DescribedSegment> completed_;
  ScanTimings timings_;
  std::size_t scans_ = 0;
  std::size_t rejected_vehicles_ = 0;
  VerificationStats verification_stats_;
  std::unique_ptr<DescriptionJob> pending_;
  std::future<void> worker_;
};

}  // namespace segmap::localization
