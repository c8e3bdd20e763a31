#include "segmap/localization/multi_robot_system.hpp"
#include "segmap/common/pose_math.hpp"
#include "segmap/common/timing.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <unordered_map>

#include "segmap/common/error.hpp"
#include "segmap/config/fields.hpp"
#include "segmap/localization/loop_closer.hpp"
#include "segmap/localization/trajectory_errors.hpp"

namespace segmap::localization {

std::vector<std::vector<std::size_t>> split_drive(const std::vector<std::size_t>& frames, std::size_t robots,
                                                  std::size_t min_scans_per_robot) {
  if (robots == 0) throw ConfigError("multi-robot: robots must be at least 1");
  const std::size_t per = frames.size() / robots;
  if (per < min_scans_per_robot)
    throw ConfigError("multi-robot: " + std::to_string(robots) + " robots leave fewer than " +
                      std::to_string(min_scans_per_robot) + " scans per robot (" + std::to_string(frames.size()) +
                      " scans)");
  std::vector<std::vector<std::size_t>> drives(robots);
  for (std::size_t r = 0; r < robots; ++r)
    drives[r].assign(frames.begin() + static_cast<std::ptrdiff_t>(r * per),
                     frames.begin() + static_cast<std::ptrdiff_t>((r + 1) * per));
  return drives;
}

struct MultiRobotSystem::Robot {
  std::unique_ptr<Localizer> localizer;
  recognition::SegmentMap map;
  PoseList odometry;
  std::vector<double> path;          ///< odometry path length from the first scan to each scan
  std::vector<std::size_t> nodes;    ///< joint node of each scan
  std::vector<std::size_t> frames;   ///< frame of each scan
  std::unordered_map<std::size_t, std::size_t> index_of_frame;
  ClosureGap gap;  ///< spacing of its closures (intra or inter, as the localized robot), by chain index
  bool prior = false;  ///< the saved map of a prior run: one fixed node, never processed
  Robot(int dim, const recognition::SegmentMapConfig& mc) : map(dim, mc) {}
  /// Chain index of the scan a map segment of this robot was described in (the prior's one node).
  std::optional<std::size_t> index_of(std::uint64_t frame) const {
    if (prior) return 0;
    const auto it = index_of_frame.find(static_cast<std::size_t>(frame));
    if (it == index_of_frame.end()) return std::nullopt;
    return it->second;
  }
};

MultiRobotSystem::MultiRobotSystem(const SegMapSystemConfig& system, const InterRobotConfig& inter,
                                   std::size_t robots, description::SegmentDescriber& describer,
                                   std::optional<recognition::SegmentMap> prior)
    : config_(system), inter_(inter), describer_(&describer), graph_(system.pose_graph) {
  config::validate(config_);
  config::validate(inter_);
  if (config_.mode != "online")
    throw ConfigError("multi-robot runs the online system: mode must be online, not '" + config_.mode + "'");
  if (config_.correct_map)
    throw ConfigError("multi-robot: correct_map true is not implemented (each robot's map stays in its odometry "
                      "frame during the run)");
  if (robots < 1 || robots > 0xfffe) throw ConfigError("multi-robot: robots must be 1..65534, not " + std::to_string(robots));
  if (prior) {
    if (prior->descriptor_dim() != describer.dim())
      throw ConfigError("multi-robot: the prior map holds " + std::to_string(prior->descriptor_dim()) +
                        "-value descriptors, the describer gives " + std::to_string(describer.dim()));
    // Robot 0: the prior map, in its own frame, as one node held fixed at the identity; its frame
    // is the reference of every robot that links to it.
    auto rb = std::make_unique<Robot>(describer.dim(), config_.map);
    rb->prior = true;
    rb->map = std::move(*prior);
    rb->map.set_config(config_.map);
    rb->odometry.push_back(Pose::Identity());
    rb->path.push_back(0.0);
    rb->nodes.push_back(graph_.add_pose(Pose::Identity()));
    rb->frames.push_back(0);
    node_robot_.push_back(0);
    node_index_.push_back(0);
    truth_.push_back(Pose::Identity());
    for (std::uint32_t i = 0; i < rb->map.slots(); ++i)
      if (rb->map.alive(i)) max_prior_id_ = std::max(max_prior_id_, rb->map.entry(i).id);
    robots_.push_back(std::move(rb));
    component_.push_back(0);
    ++robots;
  }
  for (std::size_t r = robots_.size(); r < robots; ++r) {
    auto rb = std::make_unique<Robot>(describer.dim(), config_.map);
    rb->localizer = std::make_unique<Localizer>(config_.localizer, config_.segmentation, describer,
                                                static_cast<std::uint16_t>(r), config_.map.keep_points);
    robots_.push_back(std::move(rb));
    component_.push_back(r);
  }
  candidates_.resize(robots * robots);
}

MultiRobotSystem::~MultiRobotSystem() = default;

MultiRobotSystem::Robot& MultiRobotSystem::robot(std::size_t r, const char* what) {
  if (r >= robots_.size())
    throw InputError(std::string("MultiRobotSystem::") + what + ": robot " + std::to_string(r) + " does not exist (" +
                     std::to_string(robots_.size()) + " robots)");
  return *robots_[r];
}
const MultiRobotSystem::Robot& MultiRobotSystem::robot(std::size_t r, const char* what) const {
  return const_cast<MultiRobotSystem*>(this)->robot(r, what);
}

bool MultiRobotSystem::has_prior() const { return !robots_.empty() && robots_[0]->prior; }

std::size_t MultiRobotSystem::component(std::size_t r) const { return component_.at(r); }
bool MultiRobotSystem::linked(std::size_t r) const { return component(r) == component(0); }
const PoseList& MultiRobotSystem::odometry(std::size_t r) const { return robot(r, "odometry").odometry; }
const recognition::SegmentMap& MultiRobotSystem::map(std::size_t r) const { return robot(r, "map").map; }

std::size_t MultiRobotSystem::map_segments() const {
  std::size_t n = 0;
  for (const auto& r : robots_) n += r->map.size();
  return n;
}

VerificationStats MultiRobotSystem::verification_stats() const {
  VerificationStats s;
  for (const auto& r : robots_)
    if (r->localizer) s += r->localizer->verification_stats();  // the prior map's robot has none
  return s;
}

std::size_t MultiRobotSystem::inter_candidates_pending() const {
  std::size_t n = 0;
  for (const auto& c : candidates_) n += c.size();
  return n;
}

recognition::SegmentMap MultiRobotSystem::joint_map(const recognition::SegmentMapConfig& config,
                                                    std::size_t* left_out) const {
  recognition::SegmentMapConfig keep_all = config;
  keep_all.duplicate_distance_m = 0;  // each robot's map is deduplicated already; keep every robot's view
  recognition::SegmentMap out(describer_->dim(), keep_all);
  std::size_t skipped = 0;
  std::unordered_map<std::uint64_t, std::size_t> robot_of_id;
  std::uint64_t next_id = max_prior_id_ + 1;
  for (std::size_t r = 0; r < robots_.size(); ++r) {
    const Robot& rb = *robots_[r];
    if (!linked(r)) {
      skipped += rb.map.size();
      continue;
    }
    for (std::uint32_t i = 0; i < rb.map.slots(); ++i) {
      if (!rb.map.alive(i)) continue;
      recognition::MapSegment e = rb.map.segment(i);
      if (!rb.index_of(e.frame))
        throw Error("multi-robot: map segment " + std::to_string(e.id) + " of robot " + std::to_string(r) +
                    " names frame " + std::to_string(e.frame) + ", which the robot never processed");
      // Unique ids: the prior's keep theirs, the drives' are numbered after them; without a prior,
      // robot << 48 | id.
      if (!rb.prior) {
        e.id = has_prior() ? next_id++ : (static_cast<std::uint64_t>(r) << 48) | (e.id & ((std::uint64_t{1} << 48) - 1));
        e.source = static_cast<std::uint16_t>(r);
      }
      if (!robot_of_id.emplace(e.id, r).second)
        throw Error("multi-robot: two map segments have the id " + std::to_string(e.id));
      out.insert(std::move(e), rb.map.descriptor(i));
    }
  }
  // Each segment moves with the correction of the scan that described it (the map's one mechanism).
  out.transform_entries([&](const recognition::MapEntry& e, Pose& delta) {
    const Robot& rb = *robots_[robot_of_id.at(e.id)];
    const std::size_t k = *rb.index_of(e.frame);
    delta = graph_.pose(rb.nodes[k]) * rb.odometry[k].inverse();
    return true;
  });
  out.set_config(config);
  if (left_out) *left_out = skipped;
  return out;
}

PoseList MultiRobotSystem::joint_scan_poses() const {
  PoseList out;
  for (std::size_t r = 0; r < robots_.size(); ++r)
    if (linked(r) && !robots_[r]->prior)
      for (std::size_t node : robots_[r]->nodes) out.push_back(graph_.pose(node));
  return out;
}

PoseList MultiRobotSystem::poses(std::size_t r) const {
  PoseList out;
  for (std::size_t node : robot(r, "poses").nodes) out.push_back(graph_.pose(node));
  return out;
}

double MultiRobotSystem::path(std::size_t r, std::size_t node_a, std::size_t node_b) const {
  const Robot& rb = *robots_[r];
  return std::abs(rb.path[node_index_[node_b]] - rb.path[node_index_[node_a]]);
}

void MultiRobotSystem::add_closure(ClosureKind kind, std::size_t ra, std::size_t a, std::size_t rb, std::size_t b,
                                   const Pose& T, std::size_t consistent) {
  graph_.add_loop_closure(a, b, T);
  RobotClosure c;
  c.kind = kind;
  c.robot_a = ra;
  c.node_a = a;
  c.frame_a = robots_[ra]->frames[node_index_[a]];
  c.robot_b = rb;
  c.node_b = b;
  c.frame_b = robots_[rb]->frames[node_index_[b]];
  c.T_ab = T;
  c.consistent = consistent;
  if (truth_[a] && truth_[b]) {
    const Pose truth = truth_[a]->inverse() * *truth_[b];
    c.has_error = true;
    c.error_m = (truth.inverse() * T).translation().norm();
    c.rotation_error_deg = rotation_angle_deg(truth, T);
  }
  closures_.push_back(c);
  ++pending_closures_;
}

void MultiRobotSystem::link(std::size_t ra, std::size_t a, std::size_t rb, std::size_t b, const Pose& T_ab) {
  const std::size_t ca = component(ra), cb = component(rb);
  if (ca == cb) return;
  // The higher-rooted component moves rigidly into the lower one's frame, placed by T_ab.
  const bool move_b = ca < cb;
  const Pose D = move_b ? graph_.pose(a) * T_ab * graph_.pose(b).inverse()
                        : graph_.pose(b) * T_ab.inverse() * graph_.pose(a).inverse();
  const std::size_t moved = move_b ? cb : ca, kept = move_b ? ca : cb;
  for (std::size_t r = 0; r < robots_.size(); ++r) {
    if (component_[r] != moved) continue;
    component_[r] = kept;
    for (std::size_t node : robots_[r]->nodes) graph_.set_pose(node, D * graph_.pose(node));
  }
}

bool MultiRobotSystem::optimize(RobotScanReport& rep, bool force) {
  if (pending_closures_ == 0) return false;
  if (!force && pending_closures_ < static_cast<std::size_t>(config_.loop_closure.optimize_every_n_closures))
    return false;
  // Gauge: the first node of each component's root robot is fixed, every other node is free.
  for (std::size_t r = 0; r < robots_.size(); ++r)
    if (!robots_[r]->nodes.empty()) graph_.set_fixed(robots_[r]->nodes.front(), component_[r] == r);
  const auto t0 = Clock::now();
  graph_.optimize();
  rep.pose_graph_ms += ms_since(t0);
  rep.optimized = true;
  pending_closures_ = 0;
  return true;
}

RobotScanReport MultiRobotSystem::process(std::size_t r, const ScanInput& in) {
  if (finished_) throw InputError("MultiRobotSystem::process after finish()");
  Robot& me = robot(r, "process");
  if (me.prior) throw InputError("MultiRobotSystem::process: robot 0 is the prior map; the drives are robots 1..");
  if (!in.points) throw InputError("MultiRobotSystem::process: robot " + std::to_string(r) + ": no points");
  if (!in.T_odom_sensor.matrix().allFinite() || !std::isfinite(in.time))
    throw InputError("MultiRobotSystem::process: robot " + std::to_string(r) + " frame " + std::to_string(in.frame) +
                     " has a non-finite pose or time");
  if (me.index_of_frame.count(in.frame))
    throw InputError("MultiRobotSystem::process: robot " + std::to_string(r) + " frame " + std::to_string(in.frame) +
                     " was given twice");
  static const std::vector<PointLabel> kNoLabels;
  RobotScanReport rep;
  rep.robot = r;
  rep.frame = in.frame;
  me.localizer->process(*in.points, in.labels ? *in.labels : kNoLabels, in.T_odom_sensor, in.time, in.frame);
  rep.timings = me.localizer->timings();
  rep.timings.retrieval_ms = rep.timings.verification_ms = rep.timings.icp_ms = 0;

  // The node: the robot's first is placed at its odometry pose (its own frame), later ones by
  // composing the odometry step onto the current estimate of the previous one.
  const std::size_t k = me.odometry.size();
  if (k == 0) {
    rep.node = graph_.add_pose(in.T_odom_sensor);
    me.path.push_back(0.0);
  } else {
    const Pose step = me.odometry.back().inverse() * in.T_odom_sensor;
    rep.node = graph_.add_pose(graph_.pose(me.nodes.back()) * step);
    graph_.add_odometry(me.nodes.back(), rep.node, step);
    me.path.push_back(me.path.back() + step.translation().norm());
  }
  me.odometry.push_back(in.T_odom_sensor);
  me.nodes.push_back(rep.node);
  me.frames.push_back(in.frame);
  me.index_of_frame[in.frame] = k;
  node_robot_.push_back(r);
  node_index_.push_back(k);
  truth_.push_back(in.T_true);

  for (auto& d : me.localizer->take_completed())
    rep.segments_inserted += me.map.insert(std::move(d.segment), d.descriptor).inserted ? 1 : 0;

  const bool gap_ok = me.gap.allows(config_.loop_closure, k);
  const auto gate_ok = [&](std::size_t a, const Pose& T_ab, double path_m) {  // LoopCloser's gate
    return closure_within_gate(config_.loop_closure, graph_.pose(a).inverse() * graph_.pose(rep.node), T_ab, path_m);
  };
  const auto sum_timings = [&] {
    const ScanTimings& t = me.localizer->timings();
    rep.timings.retrieval_ms += t.retrieval_ms;
    rep.timings.verification_ms += t.verification_ms;
    rep.timings.icp_ms += t.icp_ms;
  };

  // Intra-robot: the robot's own older segments, as the single-robot online system.
  const LocalizationResult own = me.localizer->localize(me.map, in.time, /*time_filter=*/true);
  sum_timings();
  rep.intra_accepted = own.accepted;
  std::size_t added_now = 0;
  if (own.accepted && gap_ok) {
    const auto it = me.index_of_frame.find(static_cast<std::size_t>(own.map_anchor_frame));
    if (it != me.index_of_frame.end()) {
      const std::size_t a = me.nodes[it->second];
      const Pose T_ab = closure_measurement(me.odometry[it->second], own.T_map_local, in.T_odom_sensor);
      if (gate_ok(a, T_ab, path(r, a, rep.node))) {
        add_closure(ClosureKind::kIntra, r, a, r, rep.node, T_ab, own.clique_size);
        rep.intra_added = true;
        ++added_now;
      } else {
        rep.intra_gated = true;
      }
    }
  }

  // Inter-robot: every other robot's segments (no time filter).
  for (std::size_t ra = 0; ra < robots_.size() && gap_ok && added_now == 0; ++ra) {
    if (ra == r) continue;
    Robot& other = *robots_[ra];
    const LocalizationResult res = me.localizer->localize(other.map, in.time, /*time_filter=*/false);
    sum_timings();
    if (!res.accepted) continue;
    ++rep.inter_accepted;
    const auto ka = other.index_of(res.map_anchor_frame);
    if (!ka) continue;
    const std::size_t a = other.nodes[*ka];
    const Pose T_ab = closure_measurement(other.odometry[*ka], res.T_map_local, in.T_odom_sensor);
    // Canonical pair (lo, hi): nodes and the frame transform hi -> lo.
    const bool a_lo = ra < r;
    const std::size_t lo = a_lo ? ra : r, hi = a_lo ? r : ra;
    Candidate cand{a_lo ? a : rep.node, a_lo ? rep.node : a, res.clique_size, a_lo ? T_ab : T_ab.inverse(),
                   a_lo ? res.T_map_local : res.T_map_local.inverse()};
    // A pair linked directly: gated from its nearest earlier constraint, like an intra closure.
    double nearest = std::numeric_limits<double>::infinity();
    for (const RobotClosure& c : closures_) {
      if (c.kind != ClosureKind::kInter) continue;
      const bool same = (c.robot_a == lo && c.robot_b == hi) || (c.robot_a == hi && c.robot_b == lo);
      if (!same) continue;
      const std::size_t c_lo = c.robot_a == lo ? c.node_a : c.node_b, c_hi = c.robot_a == lo ? c.node_b : c.node_a;
      nearest = std::min(nearest, path(lo, c_lo, cand.node_a) + path(hi, c_hi, cand.node_b));
    }
    if (std::isfinite(nearest)) {
      if (gate_ok(a, T_ab, nearest)) {
        add_closure(ClosureKind::kInter, ra, a, r, rep.node, T_ab, res.clique_size);
        ++rep.inter_added;
        ++added_now;
      } else {
        ++rep.inter_gated;
      }
      continue;
    }
    // Not linked directly: a candidate (with the stricter threshold) until enough of them agree on
    // the frame transform.
    if (res.clique_size < static_cast<std::size_t>(inter_.min_consistent)) continue;
    auto& pending = candidates_[lo * robots_.size() + hi];
    const Robot& L = *robots_[lo];
    const Robot& H = *robots_[hi];
    std::vector<std::size_t> agreeing;
    for (std::size_t i = 0; i < pending.size(); ++i) {
      const Candidate& p = pending[i];
      // A prior map has no path (one node): its separation is that of the two places in its frame.
      const double sep_lo =
          L.prior ? ((p.T_frames * H.odometry[node_index_[p.node_b]]).translation() -
                     (cand.T_frames * H.odometry[node_index_[cand.node_b]]).translation()).norm()
                  : path(lo, p.node_a, cand.node_a);
      const double sep_hi = path(hi, p.node_b, cand.node_b);
      if (std::min(sep_lo, sep_hi) < inter_.min_separation_m) continue;
      const double sep = sep_lo + sep_hi;
      // Each one's frame transform predicts the other's relative pose: both ways (a wrong transform
      // can agree in position at one place, e.g. a half turn about a point near it) and in rotation.
      const auto off = [&](const Candidate& x, const Candidate& y) {
        const Pose predicted = L.odometry[node_index_[y.node_a]].inverse() * x.T_frames * H.odometry[node_index_[y.node_b]];
        return predicted.inverse() * y.T_ab;
      };
      const Pose d1 = off(p, cand), d2 = off(cand, p);
      const double off_m = std::max(d1.translation().norm(), d2.translation().norm());
      const double off_deg = Eigen::AngleAxisd(d1.rotation()).angle() * 180.0 / M_PI;
      if (off_m <= inter_.agree_floor_m + config_.loop_closure.max_correction_fraction * sep &&
          off_deg <= inter_.agree_floor_deg + inter_.agree_deg_per_m * sep)
        agreeing.push_back(i);
    }
    if (agreeing.size() + 1 < static_cast<std::size_t>(inter_.confirmations)) {
      pending.push_back(cand);
      if (pending.size() > static_cast<std::size_t>(inter_.max_candidates)) pending.erase(pending.begin());
      ++rep.inter_candidates;
      continue;
    }
    // Confirmed: link the components by the newest association, then add every agreeing one.
    if (component(lo) != component(hi)) {
      link(lo, cand.node_a, hi, cand.node_b, cand.T_ab);
      rep.linked = true;
    }
    for (std::size_t i : agreeing) {
      const Candidate& p = pending[i];
      add_closure(ClosureKind::kInter, lo, p.node_a, hi, p.node_b, p.T_ab, p.consistent);
      ++rep.inter_added;
    }
    for (auto i = agreeing.rbegin(); i != agreeing.rend(); ++i)
      pending.erase(pending.begin() + static_cast<std::ptrdiff_t>(*i));
    add_closure(ClosureKind::kInter, ra, a, r, rep.node, T_ab, res.clique_size);
    ++rep.inter_added;
    ++added_now;
  }
  if (added_now > 0) {
    me.gap.closed_at(k);
    optimize(rep);
  }
  rep.T_world_sensor = graph_.pose(rep.node);
  return rep;
}

void MultiRobotSystem::finish() {
  if (finished_) return;
  finished_ = true;
  RobotScanReport unused;
  optimize(unused, /*force=*/true);
  for (auto& rb : robots_) {
    if (rb->prior) continue;
    rb->localizer->flush();
    for (auto& d : rb->localizer->take_completed()) rb->map.insert(std::move(d.segment), d.descriptor);
  }
}

std::vector<DrivePositionErrors> drive_position_errors(const MultiRobotSystem& sys, const std::vector<PoseList>& truth) {
  const std::size_t off = sys.has_prior() ? 1 : 0;
  const std::size_t drives = sys.robots() - off;
  if (truth.size() != drives)
    throw InputError("multi-robot errors: " + std::to_string(truth.size()) + " true trajectories for " +
                     std::to_string(drives) + " drives");
  for (std::size_t d = 0; d < drives; ++d)
    if (truth[d].size() != sys.odometry(d + off).size() || truth[d].empty())
      throw InputError("multi-robot errors: drive " + std::to_string(d) + " has " +
                       std::to_string(sys.odometry(d + off).size()) + " scans and " + std::to_string(truth[d].size()) +
                       " true poses");
  const Pose align0 = off ? Pose::Identity() : Pose(truth[0].front() * sys.poses(0).front().inverse());
  std::vector<DrivePositionErrors> out(drives);
  for (std::size_t d = 0; d < drives; ++d) {
    const PoseList est = sys.poses(d + off), od = sys.odometry(d + off);
    const Pose& start = truth[d].front();
    out[d].linked = sys.linked(d + off);
    const Pose align = out[d].linked ? align0 : Pose(start * est.front().inverse());
    const Pose align_od = start * od.front().inverse();
    PoseList est_w, own_w, od_w;
    for (const Pose& p : est) est_w.push_back(align * p);
    for (const Pose& p : est) own_w.push_back(start * est.front().inverse() * p);
    for (const Pose& p : od) od_w.push_back(align_od * p);
    out[d].joint_graph = position_errors(truth[d], est_w);
    out[d].joint_graph_at_own_start = position_errors(truth[d], own_w);
    out[d].odometry = position_errors(truth[d], od_w);
  }
  return out;
}

}  // namespace segmap::localization
