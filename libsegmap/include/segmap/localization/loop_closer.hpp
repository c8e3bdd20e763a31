#pragma once
// Loop closing over one drive: the pose graph of its scans (odometry edges), the closures
// that localizations against the map add to it, the odometry-consistency gate that keeps
// wrong closures out, and when to re-optimise. It owns neither the segment map nor the
// localizer: the online system (segmap_system.hpp) feeds it one localization per scan.
//
// Loop-closure measurement: the localization gives T (map <- local); the local segments are
// in the drive's odometry frame around the current pose b (odometry O_b), the matched map
// segments were observed around pose a, which the map holds at M_a: the odometry pose O_a
// for a map in the odometry frame, the graph's estimate P_a for a map that follows the pose
// graph's corrections. Locally the odometry is right, so the relative pose of b in a is
//   T_ab = M_a^-1 * T * O_b.

#include <cstddef>
#include <unordered_map>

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
            "whole graph is solved each time.",
            {1, 1000000});
    v.field("max_correction_fraction", max_correction_fraction,
            "Reject a closure whose relative pose differs from the current estimate by more than this fraction "
            "of the odometry path between its two poses (plus max_correction_floor_m); 0: no gate. 0.05 is 3-5x "
            "the drift of a KITTI-class odometry: it rejects the closures a weak descriptor finds on "
            "repetitive streets, wrong by far more than the drift (docs/localization.md, \"Pose graph: "
            "noise model and outliers\").",
            {0.0, 100.0});
    v.field("max_correction_floor_m", max_correction_floor_m,
            "Allowed correction of the gate at zero path length [m].", {0.0, 1e6});
  }
};

/// The odometry-consistency gate of a loop closure: true when the closure's measurement T_closure
/// differs from the graph's current estimate of the same relative pose by at most
/// max_correction_floor_m + max_correction_fraction x path_m (the odometry path between the two
/// poses); always true when the gate is off (max_correction_fraction <= 0).
bool closure_within_gate(const LoopCloserConfig& config, const Pose& current_relative, const Pose& T_closure,
                         double path_m);

/// The loop-closure measurement (above): the relative pose of the localized scan b in its anchor
/// a, T_ab = M_a^-1 * T_map_local * O_b, with M_a the anchor's pose in the map's frame,
/// T_map_local the localization (map <- odometry frame) and O_b b's odometry pose.
Pose closure_measurement(const Pose& M_a, const Pose& T_map_local, const Pose& O_b);

/// The spacing of one drive's closures (min_scans_between_closures): where its last closure was.
class ClosureGap {
 public:
  /// A closure at scan `index` of the drive is allowed: the drive has none yet, or `index` is at
  /// least min_scans_between_closures after the last one.
  bool allows(const LoopCloserConfig& config, std::size_t index) const {
    return !any_ || index >= last_ + static_cast<std::size_t>(config.min_scans_between_closures);
  }
  /// A closure was added at scan `index`.
  void closed_at(std::size_t index) {
    any_ = true;
    last_ = index;
  }

 private:
  bool any_ = false;
  std::size_t last_ = 0;
};

/// What one localization did to the pose graph.
struct ClosureOutcome {
  bool added = false;
  bool gated = false;  ///< accepted localization rejected by the odometry-consistency gate
  std::size_t anchor_node = 0;
  Pose T_anchor_node = Pose::Identity();  ///< the measurement (when added or gated)
  bool optimized = false;                 ///< the graph was re-optimised after this closure
  double pose_graph_ms = 0;
};

class LoopCloser {
 public:
  LoopCloser(const LoopCloserConfig& config, const PoseGraphConfig& pose_graph);

  /// Adds the node of the next scan: its odometry pose, linked to the previous scan's node by
  /// the odometry step. Frames must be unique. Returns the node.
  std::size_t add_scan(const Pose& T_odom_sensor, std::size_t frame);

  /// Turns the localization of the latest scan into a closure, or not (not accepted, too soon
  /// after the last closure, anchor not of this drive, or gated). `map_follows_graph`: the map
  /// holds the anchor at the graph's estimate (else at its odometry pose). Re-optimises every
  /// optimize_every_n_closures closures.
  ClosureOutcome close(const LocalizationResult& localization, bool map_follows_graph);

  /// Optimises pending closures (end of the drive); true when it did.
  bool finish();

  /// Node of a frame of this drive; false when the frame is not one.
  bool node_of_frame(std::size_t frame, std::size_t& node) const;
  std::size_t frame_of_node(std::size_t node) const { return frames_.at(node); }
  std::size_t size() const { return odometry_.size(); }
  /// Current estimate of every scan, in order.
  PoseList poses() const { return graph_.poses(); }
  const PoseList& odometry() const { return odometry_; }
  const PoseGraph& graph() const { return graph_; }
  const LoopCloserConfig& config() const { return config_; }

 private:
  LoopCloserConfig config_;
  PoseGraph graph_;
  PoseList odometry_;
  std::vector<std::size_t> frames_;
  std::unordered_map<std::size_t, std::size_t> node_of_frame_;
  ClosureGap gap_;
  std::size_t pending_closures_ = 0;
};

}  // namespace segmap::localization
