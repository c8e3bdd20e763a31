#pragma once
// Online loop closure over one drive: every scan is segmented and described, complete
// segments enter the drive's own segment map, the current local segments are localized
// against the part of the map older than the time filter, and each accepted localization
// becomes a loop-closure constraint of an SE(3) pose graph over the odometry, which is
// re-optimised incrementally.
//
// Loop-closure measurement: the localization gives T (map <- local) in the odometry frame;
// the map segments were observed around pose a, the local ones around the current pose b,
// both with odometry O. Locally the odometry is right, so the relative pose of b in a is
//   T_ab = O_a^-1 * T * O_b.

#include <unordered_map>
#include <vector>

#include "segmap/localization/localizer.hpp"
#include "segmap/localization/pose_graph.hpp"

namespace segmap::localization {

struct LoopCloserConfig {
  int min_scans_between_closures = 5;
  int optimize_every_n_closures = 1;
  double max_correction_fraction = 0.05;
  double max_correction_floor_m = 10.0;

  template <class V>
  void visit(V& v) {
    v.field("min_scans_between_closures", min_scans_between_closures,
            "After a loop closure, the next is added no earlier than this many scans later.", {0, 1000000});
    v.field("optimize_every_n_closures", optimize_every_n_closures,
            "Re-optimise the pose graph after every n-th loop closure (and at the end of the drive); the "
            "whole graph is solved each time, about 1 s at 4000 poses.",
            {1, 1000000});
    v.field("max_correction_fraction", max_correction_fraction,
            "Reject a closure whose relative pose differs from the current estimate by more than this fraction "
            "of the odometry path between its two poses (plus max_correction_floor_m); 0: no gate. 0.05 is 3-5x "
            "the drift of a KITTI-class odometry; on the first 1200 scans of the simulated town-loops drive the "
            "eigenvalue descriptor's 22 closures were all 230-260 m wrong, and the gate rejects every one "
            "(without it the loop-closed trajectory ends 280 m off instead of 8 m).",
            {0.0, 100.0});
    v.field("max_correction_floor_m", max_correction_floor_m,
            "Allowed correction of the gate at zero path length [m].", {0.0, 1e6});
  }
};

struct LoopCloserReport {
  std::size_t node = 0;
  LocalizationResult localization;
  bool closure_added = false;
  bool closure_gated = false;  ///< accepted localization rejected by the odometry-consistency gate
  std::size_t anchor_node = 0;
  Pose T_anchor_node = Pose::Identity();  ///< the measurement added (when closure_added)
  ScanTimings timings;
  double map_update_ms = 0, pose_graph_ms = 0;
  double total_ms() const { return timings.total_ms() + map_update_ms + pose_graph_ms; }
};

class LoopCloser {
 public:
  LoopCloser(const LoopCloserConfig& config, const LocalizerConfig& localizer,
             const segmentation::SegmentationPipelineConfig& segmentation, const recognition::SegmentMapConfig& map,
             const PoseGraphConfig& pose_graph, SegmentDescriber& describer);

  /// One scan with its (drifting) odometry pose.
  LoopCloserReport process(const PointCloud& points, const std::vector<PointLabel>& labels,
                           const Pose& T_odom_sensor, double time, std::size_t frame);

  /// Completes the remaining tracks into the map and optimises pending closures (end of the drive).
  void finish();
  /// Optimised pose of every processed scan, in order.
  PoseList poses() const { return graph_.poses(); }
  const PoseList& odometry() const { return odometry_; }
  const PoseGraph& graph() const { return graph_; }
  const recognition::SegmentMap& map() const { return map_; }
  const Localizer& localizer() const { return localizer_; }

 private:
  LoopCloserConfig config_;
  Localizer localizer_;
  recognition::SegmentMap map_;
  PoseGraph graph_;
  PoseList odometry_;
  std::unordered_map<std::size_t, std::size_t> node_of_frame_;
  std::size_t last_closure_node_ = 0;
  bool any_closure_ = false;
  std::size_t pending_closures_ = 0;
};

}  // namespace segmap::localization
