#pragma once
// Multi-robot SegMap: the online system (segmap_system.hpp) with several sources. Every robot
// segments and describes its own scans (one Localizer each) and drives with its own odometry, in
// its own odometry frame; the frames are unknown to each other. The map is shared: each robot's
// completed segments enter it tagged with their robot (MapSegment::source), held in that robot's
// odometry frame (as the single-robot online map, correct_map false). It is kept as one
// SegmentMap per source, so that a clique never mixes segments of two frames and the duplicate
// rule never lets one robot's segment evict another's that merely has the same coordinates in
// a different frame.
//
// ONE joint pose graph holds all robots' nodes: each robot a chain of odometry edges. Each scan
// is localized against the shared map:
//   own older segments (time filter)  -> intra-robot loop closure, T_ab = O_a^-1 T O_b, spaced and
//                                       gated against the odometry as LoopCloser does (the same
//                                       closure_measurement, ClosureGap and closure_within_gate);
//   another robot's segments          -> inter-robot constraint between that robot's node a (the
//                                       median frame of the matched segments) and this scan's b,
//                                       T_ab = O_a^-1 T O_b with each robot's own odometry
//                                       (T maps b's odometry frame onto a's).
//
// Gauge: the robots linked by accepted inter-robot constraints form components; each component's
// root (the first node of its lowest-numbered robot) is held fixed, every other node is free.
// Robot 0's first node is therefore always fixed, and a robot with no inter-robot link yet is
// anchored at its own first odometry pose: its chain is solved alone, as a single robot's would
// be, and the solve is never singular. When a constraint links two components, the higher one is
// moved rigidly into the lower one's frame by that constraint (P <- P_a T_ab P_b^-1 P), its root
// is released and the joint graph is re-optimised.
//
// Inter-robot acceptance: between robots not yet linked there is no prior to gate against, and a
// wrong link would pull a whole trajectory away, so an association is only a candidate until
// `confirmations` associations of the same pair (min_consistent or more correspondences each,
// at least min_separation_m apart on both robots' paths) agree on the frame transform: the second's relative pose predicted with the first's transform,
// O_a2^-1 T_1 O_b2, lies within agree_floor_m + loop_closure.max_correction_fraction x (odometry
// path between a1 and a2 plus between b1 and b2) of its measured one. Then all agreeing candidates
// are added. A wrong association implies an unrelated transform, so two wrong ones agree only by
// coincidence, while true ones agree up to the drift between them. Between robots already linked
// directly, a constraint is gated like an intra-robot closure, the path counted from the nearest
// earlier constraint of the pair (along both robots' chains). Pairs linked only through a third
// robot still need the agreement.

//
// A prior map (yesterday's saved map, map_file.hpp) is robot 0 of such a system: one node fixed at
// the identity of the map's frame and every saved segment; an association of a drive's scan with it
// is an inter-robot constraint from that node (an absolute pose of the scan in the map's frame),
// confirmed and gated like any other (its separation in the map is that of the two places). A drive
// linked to it is solved in the map's frame; joint_map() is then the prior plus the drives' segments.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "segmap/localization/localizer.hpp"
#include "segmap/localization/pose_graph.hpp"
#include "segmap/localization/segmap_system.hpp"
#include "segmap/recognition/segment_map.hpp"

namespace segmap::localization {

struct InterRobotConfig {
  int min_consistent = 10;
  int confirmations = 2;
  double agree_floor_m = 2.0;
  double agree_floor_deg = 3.0;
  double agree_deg_per_m = 0.05;
  double min_separation_m = 30.0;
  int max_candidates = 20;

  template <class V>
  void visit(V& v) {
    v.field("min_consistent", min_consistent,
            "An association of two robots not yet linked directly is a candidate only with at least this many "
            "consistent correspondences (stricter than localizer.verification.min_consistent, which applies to "
            "every association: wrong inter-robot associations reached that one in the measured runs; "
            "docs/localization.md, \"Multi-robot\").",
            {1, 100000});
    v.field("confirmations", confirmations,
            "Associations of a robot pair not yet linked that must agree on the frame transform before the "
            "first inter-robot constraints are added (1: accept the first association).",
            {1, 1000});
    v.field("agree_floor_m", agree_floor_m,
            "Two associations agree when the second's relative pose, predicted with the first's frame "
            "transform, is within this [m] plus loop_closure.max_correction_fraction x the odometry path between "
            "them (both robots) of its measurement.",
            {0.0, 1e6});
    v.field("agree_floor_deg", agree_floor_deg,
            "... and their rotations within this [deg] plus agree_deg_per_m x the same path.", {0.0, 180.0});
    v.field("agree_deg_per_m", agree_deg_per_m,
            "Allowed rotation disagreement per metre of path [deg/m] (0.05: 5x a KITTI-class heading drift).",
            {0.0, 10.0});
    v.field("min_separation_m", min_separation_m,
            "Agreeing associations must be this far apart [m] on each robot's path: associations of the same two "
            "places share their segments, so they are not independent and a wrong one would confirm itself.",
            {0.0, 1e6});
    v.field("max_candidates", max_candidates,
            "Unconfirmed associations kept per robot pair (the oldest is dropped).", {1, 100000});
  }
};

/// One recorded drive as `robots` simultaneous drives (the multi-robot runs of segmap-localize):
/// `frames` cut into `robots` contiguous drives of frames.size() / robots scans each (the remainder
/// dropped), drive r holding frames[r * per, (r + 1) * per). Throws ConfigError when robots is 0 or
/// that leaves fewer than `min_scans_per_robot` scans per robot.
std::vector<std::vector<std::size_t>> split_drive(const std::vector<std::size_t>& frames, std::size_t robots,
                                                  std::size_t min_scans_per_robot = 10);

enum class ClosureKind { kNone, kIntra, kInter };

/// One constraint in the joint graph.
struct RobotClosure {
  ClosureKind kind = ClosureKind::kNone;
  std::size_t robot_a = 0, node_a = 0, frame_a = 0;  ///< anchor (the map segments' robot)
  std::size_t robot_b = 0, node_b = 0, frame_b = 0;  ///< the localized scan
  Pose T_ab = Pose::Identity();
  std::size_t consistent = 0;  ///< clique size of the association
  bool has_error = false;      ///< both true poses known
  double error_m = 0, rotation_error_deg = 0;
};

struct RobotScanReport {
  std::size_t robot = 0, frame = 0;
  std::size_t node = 0;  ///< joint-graph node
  /// Accepted associations of this scan: against its own map and against other robots'.
  bool intra_accepted = false;
  std::size_t inter_accepted = 0;
  /// What the scan did to the graph.
  bool intra_added = false, intra_gated = false;
  std::size_t inter_added = 0;       ///< constraints added now (a confirmation adds its candidates too)
  std::size_t inter_candidates = 0;  ///< associations kept as unconfirmed candidates
  std::size_t inter_gated = 0;       ///< rejected by the gate of a directly linked pair
  bool linked = false;               ///< this scan linked two components
  bool optimized = false;
  double pose_graph_ms = 0;
  std::size_t segments_inserted = 0;
  Pose T_world_sensor = Pose::Identity();  ///< estimate, in its component's root frame
  ScanTimings timings;                     ///< retrieval/verification summed over the maps
};

class MultiRobotSystem {
 public:
  /// `system` must be an online configuration (mode online, correct_map false); `describer` must
  /// outlive the system. Throws ConfigError on a bad config.
  ///
  /// `prior`: a saved map (map_file.hpp) to localize against, e.g. yesterday's. It becomes robot 0:
  /// one node held fixed at the identity of the map's frame, holding every segment, never processed;
  /// the `robots` drives are robots 1..robots, and associations against the prior are inter-robot
  /// constraints from that node (confirmed like any other before the first links a drive), so a
  /// linked drive's estimates are in the map's frame. The prior's frame is taken as the truth's for
  /// the errors (a map built from ground-truth poses, e.g. map-query's; approximately an online
  /// map's corrected frame).
  MultiRobotSystem(const SegMapSystemConfig& system, const InterRobotConfig& inter, std::size_t robots,
                   description::SegmentDescriber& describer, std::optional<recognition::SegmentMap> prior = std::nullopt);
  ~MultiRobotSystem();
  MultiRobotSystem(const MultiRobotSystem&) = delete;
  MultiRobotSystem& operator=(const MultiRobotSystem&) = delete;

  /// The next scan of `robot` (its odometry pose in its own frame; frames unique per robot).
  RobotScanReport process(std::size_t robot, const ScanInput& scan);
  /// Optimises pending constraints and completes the remaining tracks into the map. Idempotent.
  void finish();

  /// Robots in the system, the prior included.
  std::size_t robots() const { return robots_.size(); }
  /// Robot 0 is a prior map (not a drive).
  bool has_prior() const;
  /// Estimates of the robot's scans, in its component's root frame (robot 0's odometry frame
  /// when linked(robot)).
  PoseList poses(std::size_t robot) const;
  const PoseList& odometry(std::size_t robot) const;
  /// In robot 0's component (its poses are in robot 0's frame).
  bool linked(std::size_t robot) const;
  const std::vector<RobotClosure>& closures() const { return closures_; }
  const PoseGraph& graph() const { return graph_; }
  /// The shared map's segments of one robot (in its odometry frame) and their total.
  const recognition::SegmentMap& map(std::size_t robot) const;
  std::size_t map_segments() const;
  std::size_t inter_candidates_pending() const;
  /// Clique searches of every robot's verifications so far.
  VerificationStats verification_stats() const;

  /// One map of the robots linked to robot 0, in robot 0's frame, for saving (map_file.hpp): every
  /// segment moved with the joint graph's correction of the scan that described it (its estimate
  /// times the inverse of its odometry pose), ids made unique (robot << 48 | id), `source` its robot.
  /// Segments of robots not linked to robot 0 have no place in that frame: left out, counted in
  /// `left_out`. Nearby segments of different robots are all kept (no duplicate replacement across
  /// robots); the returned map has `config`. Call after finish().
  recognition::SegmentMap joint_map(const recognition::SegmentMapConfig& config, std::size_t* left_out = nullptr) const;
  /// The estimates of every scan of the robots linked to robot 0 (robot 0's frame), robot by robot
  /// (a prior map's node is not a scan: left out).
  PoseList joint_scan_poses() const;

 private:
  struct Robot;
  struct Candidate {
    std::size_t node_a, node_b, consistent;
    Pose T_ab, T_frames;  ///< T_frames: b's odometry frame -> a's (the localization's T)
  };
  Robot& robot(std::size_t r, const char* what);
  const Robot& robot(std::size_t r, const char* what) const;
  std::size_t component(std::size_t r) const;
  void add_closure(ClosureKind kind, std::size_t ra, std::size_t a, std::size_t rb, std::size_t b, const Pose& T,
                   std::size_t consistent);
  void link(std::size_t ra, std::size_t a, std::size_t rb, std::size_t b, const Pose& T_ab);
  /// Re-optimises after every optimize_every_n_closures constraints (`force`: any pending).
  bool optimize(RobotScanReport& rep, bool force = false);
  double path(std::size_t r, std::size_t node_a, std::size_t node_b) const;
  std::size_t robot_of_node(std::size_t node) const { return node_robot_.at(node); }

  SegMapSystemConfig config_;
  InterRobotConfig inter_;
  description::SegmentDescriber* describer_;
  std::vector<std::unique_ptr<Robot>> robots_;
  PoseGraph graph_;
  std::vector<std::size_t> node_robot_, node_index_;  ///< joint node -> robot, index in its chain
  std::vector<std::optional<Pose>> truth_;            ///< per joint node
  std::vector<std::size_t> component_;                ///< per robot: its component's root robot
  std::vector<RobotClosure> closures_;
  /// Unconfirmed associations per (a, b) robot pair, index a * robots + b.
  std::vector<std::vector<Candidate>> candidates_;
  std::size_t pending_closures_ = 0;
  std::uint64_t max_prior_id_ = 0;
  bool finished_ = false;
};

/// One drive's position errors against its truth, one per scan (trajectory_errors.hpp's position_errors).
struct DrivePositionErrors {
  bool linked = false;              ///< in robot 0's component: the joint graph's estimates are in its frame
  std::vector<double> joint_graph;  ///< the graph's estimates in the reference frame (below)
  std::vector<double> joint_graph_at_own_start;  ///< the estimates aligned at the drive's own true start (its shape alone)
  std::vector<double> odometry;                  ///< the odometry aligned at the drive's own true start
};

/// The position errors of the drives of `sys` (its robots after the prior map, if any), `truth[d]`
/// the true poses of drive d's scans. The reference frame of the joint graph is robot 0's, aligned to
/// the truth at robot 0's first scan; with a prior map the map's, taken as the truth's (no
/// alignment). A drive not linked to robot 0 is aligned at its own true start, and so is each
/// drive's odometry (the odometry is given every start for free). Throws InputError when `truth`
/// does not have one list per drive and one pose per scan.
std::vector<DrivePositionErrors> drive_position_errors(const MultiRobotSystem& sys, const std::vector<PoseList>& truth);

}  // namespace segmap::localization
