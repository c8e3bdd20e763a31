#pragma once
// SegmentationPipeline: posed scans in, segment tracks out.
//
//   SegmentationPipeline pipe(config);
//   for (each scan) {
//     const ScanResult& r = pipe.process(scan.points, scan.labels, T_w_velo, time, frame);
//     r.merges;     // merge events of this scan (from -> into, into < from)
//     r.completed;  // tracks that ended with this scan (stopped growing, left the map or merged away)
//     pipe.segments();  // the reportable segments of the local map now
//   }
//   std::vector<Track> rest = pipe.flush();  // completes every remaining track
//
// Per scan: points beyond the local map's radius (x-y, sensor frame) are dropped, the
// ground is removed (when configured), the remaining points are transformed into the
// world and accumulated in the local map; whole segments with a voxel outside the radius
// around the new position leave the map (their tracks complete); the voxels that became
// active are segmented incrementally; every segment of reportable size
// (min..max_segment_points voxels) that grew by `observation_growth` since its last
// observation gets a new one.

#include <memory>
#include <string>
#include <unordered_set>
#include <vector>

#include "segmap/common/types.hpp"
#include "segmap/mapping/local_map.hpp"
#include "segmap/segmentation/euclidean_segmenter.hpp"
#include "segmap/segmentation/ground_removal.hpp"
#include "segmap/segmentation/smoothness_segmenter.hpp"
#include "segmap/segmentation/track.hpp"

namespace segmap::segmentation {

struct TrackConfig {
  int min_segment_points = 100;
  int max_segment_points = 15000;
  double observation_growth = 0.1;
  int complete_after_scans = 50;

  template <class V>
  void visit(V& v) {
    v.field("min_segment_points", min_segment_points,
            "Smallest segment (in active voxels = points) that is reported and observed.", {1, 100000000});
    v.field("max_segment_points", max_segment_points, "Largest segment that is reported and observed.",
            {1, 100000000});
    v.field("observation_growth", observation_growth,
            "A new observation is stored when a segment has grown by this fraction since its last one.",
            {0.0, 100.0});
    v.field("complete_after_scans", complete_after_scans,
            "A track completes (end 'stopped-growing') when its segment has not grown for this many scans; "
            "the segment stays in the map for segmentation but gets no further observation. 0 = only "
            "leaving the map, merging or the end of the sequence complete a track.",
            {0, 100000000});
  }

  template <class R>
  void relations(R& r) const {
    r.ordered("min_segment_points", min_segment_points, "max_segment_points", max_segment_points);
  }
};

struct SegmentationPipelineConfig {
  mapping::LocalMapConfig local_map;
  GroundRemovalConfig ground_removal;
  std::string segmenter = "euclidean";
  EuclideanSegmenterConfig euclidean;
  SmoothnessSegmenterConfig smoothness;
  TrackConfig tracks;
  double min_range_m = 2.0;

  template <class V>
  void visit(V& v) {
    v.section("local_map", local_map, "Voxel grid around the robot.");
    v.section("ground_removal", ground_removal, "Per-scan ground removal (sensor frame).");
    v.choice("segmenter", segmenter, {"euclidean", "smoothness"},
             "Incremental segmentation: Euclidean region growing (outdoor, after ground removal) or "
             "smoothness region growing on normals (planar structure, indoor).");
    v.section("euclidean", euclidean, "Parameters of the Euclidean segmenter.");
    v.section("smoothness", smoothness, "Parameters of the smoothness segmenter.");
    v.section("tracks", tracks, "Reporting and observations of segments.");
    v.field("min_range_m", min_range_m, "Returns closer than this to the sensor are dropped (the vehicle) [m].",
            {0.0, 100.0});
  }
};

/// A reportable segment of the local map, as it is now.
struct SegmentSnapshot {
  SegmentId id = 0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3f> points;  ///< world frame, one per active voxel
  std::vector<PointLabel> labels;       ///< empty when no labels were given
};

/// What one call of process() did.
struct ScanResult {
  std::size_t frame = 0;
  std::size_t input_points = 0;
  std::size_t ground_points = 0;
  std::size_t inserted_points = 0;
  std::size_t newly_active_voxels = 0;
  std::size_t num_voxels = 0;            ///< in the local map after the scan
  std::size_t num_segments = 0;          ///< all segments, any size
  std::size_t num_reportable_segments = 0;
  std::size_t new_observations = 0;
  std::vector<MergeEvent> merges;
  std::vector<Track> completed;
  /// Ground mask of the input scan (1 = ground), one per input point.
  std::vector<std::uint8_t> ground_mask;
  double ground_ms = 0, map_ms = 0, segmentation_ms = 0, tracks_ms = 0;
  double total_ms() const { return ground_ms + map_ms + segmentation_ms + tracks_ms; }
};

class SegmentationPipeline {
 public:
  /// Throws ConfigError on an invalid config.
  explicit SegmentationPipeline(const SegmentationPipelineConfig& config);
  ~SegmentationPipeline();
  SegmentationPipeline(SegmentationPipeline&&) noexcept;
  SegmentationPipeline& operator=(SegmentationPipeline&&) noexcept;

  /// Processes one scan. `points` in the sensor frame; `labels` one per point or empty;
  /// `T_w_sensor` the sensor pose in the world. The reference stays valid until the next call.
  const ScanResult& process(const PointCloud& points, const std::vector<PointLabel>& labels,
                            const Pose& T_w_sensor, double time, std::size_t frame);

  /// Completes every remaining track (end kFlushed) and empties the map; segment ids keep
  /// counting, so a pipeline can go on with another sequence.
  std::vector<Track> flush();

  /// Reportable segments now (size within the track limits), ascending id.
  std::vector<SegmentSnapshot> segments() const;
  /// The track of a segment still in the map (observations so far), or null when the segment
  /// has no observation yet or does not exist.
  const Track* open_track(SegmentId id) const {
    const auto it = open_.find(id);
    return it == open_.end() ? nullptr : &it->second.track;
  }
  std::size_t num_open_tracks() const { return open_.size(); }
  /// Every segment of the map, whatever its size.
  const SegmentSet& segment_set() const { return segments_; }
  const mapping::LocalMap& local_map() const { return map_; }
  const IncrementalSegmenter& segmenter() const { return *segmenter_; }
  const SegmentationPipelineConfig& config() const { return config_; }
  std::size_t scans_processed() const { return scan_index_; }

 private:
  struct OpenTrack {
    Track track;
    std::size_t last_size = 0;
    std::size_t last_growth_scan = 0;  ///< scan_index_ of the last scan in which the segment grew
  };
  Observation observe(const Segment& s, const Pose& pose, double time, std::size_t frame) const;
  void complete(SegmentId id, TrackEnd end, SegmentId into, std::size_t frame, std::vector<Track>& out);
  void fill_points(const Segment& s, std::vector<Eigen::Vector3f>& pts, std::vector<PointLabel>& labels,
                   Eigen::Vector3d& centroid) const;

  SegmentationPipelineConfig config_;
  mapping::LocalMap map_;
  SegmentSet segments_;
  std::unique_ptr<IncrementalSegmenter> segmenter_;
  GroundDetector ground_;
  std::unordered_map<SegmentId, OpenTrack> open_;
  /// Segments whose track completed while they stay in the map (stopped growing): never observed again.
  std::unordered_set<SegmentId> finished_;
  ScanResult result_;
  std::size_t scan_index_ = 0;
  bool have_labels_ = false;
  // scratch
  std::vector<Eigen::Vector3f> world_;
  std::vector<std::uint32_t> world_labels_;
  std::vector<mapping::VoxelId> newly_active_;
};

/// Builds the segmenter named by config.segmenter.
std::unique_ptr<IncrementalSegmenter> make_segmenter(const SegmentationPipelineConfig& config);

}  // namespace segmap::segmentation
