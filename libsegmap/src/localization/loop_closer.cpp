#include "segmap/localization/loop_closer.hpp"

#include <chrono>

#include "segmap/common/error.hpp"
#include "segmap/config/fields.hpp"

namespace segmap::localization {

LoopCloser::LoopCloser(const LoopCloserConfig& config, const PoseGraphConfig& pose_graph)
    : config_(config), graph_(pose_graph) {
  config::validate(config_);
  config::validate(pose_graph);
}

std::size_t LoopCloser::add_scan(const Pose& T_odom_sensor, std::size_t frame) {
  if (node_of_frame_.count(frame))
    throw InputError("LoopCloser: frame " + std::to_string(frame) + " was added twice");
  const std::size_t node = odometry_.empty() ? graph_.add_pose(T_odom_sensor)
                                             : graph_.add_pose_with_odometry(odometry_.back().inverse() * T_odom_sensor);
  odometry_.push_back(T_odom_sensor);
  frames_.push_back(frame);
  node_of_frame_[frame] = node;
  return node;
}

bool LoopCloser::node_of_frame(std::size_t frame, std::size_t& node) const {
  const auto it = node_of_frame_.find(frame);
  if (it == node_of_frame_.end()) return false;
  node = it->second;
  return true;
}

Pose closure_measurement(const Pose& M_a, const Pose& T_map_local, const Pose& O_b) {
  return M_a.inverse() * T_map_local * O_b;
}

bool closure_within_gate(const LoopCloserConfig& config, const Pose& current_relative, const Pose& T_closure,
                         double path_m) {
  if (config.max_correction_fraction <= 0) return true;
  const double correction = (current_relative.translation() - T_closure.translation()).norm();
  return correction <= config.max_correction_floor_m + config.max_correction_fraction * path_m;
}

ClosureOutcome LoopCloser::close(const LocalizationResult& loc, bool map_follows_graph) {
  ClosureOutcome out;
  if (odometry_.empty() || !loc.accepted) return out;
  const std::size_t node = odometry_.size() - 1;
  if (!gap_.allows(config_, node) || !node_of_frame(static_cast<std::size_t>(loc.map_anchor_frame), out.anchor_node))
    return out;
  const Pose M_a = map_follows_graph ? graph_.pose(out.anchor_node) : odometry_[out.anchor_node];
  out.T_anchor_node = closure_measurement(M_a, loc.T_map_local, odometry_[node]);
  if (config_.max_correction_fraction > 0) {
    double path = 0;
    for (std::size_t k = out.anchor_node + 1; k <= node; ++k)
      path += (odometry_[k].translation() - odometry_[k - 1].translation()).norm();
    const Pose current = graph_.pose(out.anchor_node).inverse() * graph_.pose(node);
    if (!closure_within_gate(config_, current, out.T_anchor_node, path)) {
      out.gated = true;
      return out;
    }
  }
  graph_.add_loop_closure(out.anchor_node, node, out.T_anchor_node);
  out.added = true;
  gap_.closed_at(node);
  if (++pending_closures_ >= static_cast<std::size_t>(config_.optimize_every_n_closures)) {
    const auto t0 = std::chrono::steady_clock::now();
    graph_.optimize();
    pending_closures_ = 0;
    out.optimized = true;
    out.pose_graph_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  }
  return out;
}

bool LoopCloser::finish() {
  if (pending_closures_ == 0) return false;
  graph_.optimize();
  pending_closures_ = 0;
  return true;
}

}  // namespace segmap::localization
