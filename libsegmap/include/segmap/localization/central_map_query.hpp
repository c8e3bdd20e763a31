#pragma once
// Centralised multi-robot map query: several robots, each placed by its own trusted poses (e.g.
// the ground truth) in one common frame, and one central map. Each step every robot takes one
// scan; the robots segment and describe their scans in parallel (one Localizer and one thread
// each); then, robot by robot, the central side inserts the robot's completed segments into the
// map and localizes the robot's scan against it. A robot's own segments are time-filtered, the
// other robots' are always candidates (Localizer::localize's own_source_only). There is no pose
// graph: the poses are trusted, and an association is scored against the truth.
//
// It also counts what the robots would send to the centre per kind: their local clouds (12 bytes
// a point), their described segments (12 bytes a point), or their descriptors only (as f32 values
// or as int8 codes, each with descriptor_metadata_bytes of metadata).
//
// The drive-level multi-robot system with odometry and a joint pose graph is MultiRobotSystem
// (multi_robot_system.hpp); split_drive (there) cuts one recorded drive into the robots' drives.

#include <cstddef>
#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include "segmap/description/segment_describer.hpp"
#include "segmap/localization/localizer.hpp"
#include "segmap/recognition/segment_map.hpp"
#include "segmap/segmentation/pipeline.hpp"

namespace segmap::localization {

struct CentralMapQueryConfig {
  // The robots' side ...
  int robots = 2;
  segmentation::SegmentationPipelineConfig segmentation;
  LocalizerConfig localizer;
  int descriptor_metadata_bytes = 36;
  // ... and the centre's.
  recognition::SegmentMapConfig map;

  template <class V>
  void visit(V& v) {
    v.field("robots", robots, "Robots, each with its own Localizer and map source id (0..robots-1).", {1, 65535});
    v.section("segmentation", segmentation, "Segmentation pipeline of every robot.");
    v.section("localizer", localizer, "Retrieval and verification of every robot.");
    v.field("descriptor_metadata_bytes", descriptor_metadata_bytes,
            "Bandwidth counts: metadata bytes a robot sends with each descriptor (the paper's 288 bits).",
            {0, 1000000});
    v.section("map", map, "The central segment map.");
  }
};

/// One robot's scan of a step, as the step's reader fills it.
struct CentralQueryScan {
  PointCloud points;               ///< sensor frame
  std::vector<PointLabel> labels;  ///< one per point, or empty
  Pose T_world_sensor = Pose::Identity();  ///< the trusted pose that places the scan and its segments
  double time = 0.0;
  std::size_t frame = 0;
  std::optional<Pose> T_true;  ///< when known: the errors of the scan's association
};

/// What the central map made of one robot's scan.
struct CentralQueryRecord {
  std::size_t step = 0, robot = 0, frame = 0;
  bool accepted = false;                   ///< the association was accepted
  Pose T_world_sensor = Pose::Identity();  ///< accepted: T_map_local * the scan's pose
  std::size_t inliers = 0;                 ///< the localization's inliers
  std::size_t clique_size = 0;             ///< largest consistent set, also when not accepted
  /// Accepted with T_true: the estimate's position and rotation error.
  bool has_error = false;
  double error_m = 0, rotation_error_deg = 0;
  std::size_t points = 0;  ///< the scan's points (the local cloud a robot would send)
  /// The robot's segmentation and description of the scan, with the central retrieval and
  /// verification times.
  ScanTimings timings;
  double map_update_ms = 0;  ///< inserting the robot's completed segments into the map
};

/// Totals over the steps so far.
struct CentralMapQueryCounts {
  std::size_t robots = 0, steps = 0;
  std::size_t associations = 0;                     ///< accepted associations
  std::vector<std::size_t> associations_per_robot;
  double playback_s = 0;  ///< robot 0's time from its first scan to its latest
  /// What the robots would have sent [bytes]: local clouds, described segments, descriptors as
  /// f32 values, descriptors as int8 codes.
  std::size_t cloud_bytes = 0, segment_bytes = 0, descriptor_bytes = 0, descriptor_int8_bytes = 0;
  std::size_t map_segments = 0;
  VerificationStats verification;  ///< every robot's clique searches
};

class CentralMapQuery {
 public:
  /// Fills robot `robot`'s scan of the current step. Called concurrently, one thread per robot.
  using ScanReader = std::function<void(std::size_t robot, CentralQueryScan& scan)>;

  /// `describer` must outlive the query. Throws ConfigError on a bad config.
  CentralMapQuery(const CentralMapQueryConfig& config, description::SegmentDescriber& describer);
  ~CentralMapQuery();
  CentralMapQuery(const CentralMapQuery&) = delete;
  CentralMapQuery& operator=(const CentralMapQuery&) = delete;

  /// One step: reads and processes every robot's next scan in parallel, then updates the map and
  /// localizes each robot against it, robot 0 first. Returns one record per robot, in robot order.
  /// An exception of the reader or of a robot's processing is rethrown after all the robots'
  /// threads have ended; the query is then not to be stepped again.
  std::vector<CentralQueryRecord> step(const ScanReader& read);

  const CentralMapQueryConfig& config() const { return config_; }
  /// The central map: every robot's completed segments, tagged with their robot (MapSegment::source).
  const recognition::SegmentMap& map() const { return map_; }
  CentralMapQueryCounts counts() const;

 private:
  CentralMapQueryConfig config_;
  description::SegmentDescriber* describer_;
  std::vector<std::unique_ptr<Localizer>> robots_;
  recognition::SegmentMap map_;
  CentralMapQueryCounts counts_;
  double first_time_ = 0;
};

}  // namespace segmap::localization
