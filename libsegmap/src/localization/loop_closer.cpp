#include "segmap/localization/loop_closer.hpp"

#include <chrono>

#include "segmap/config/fields.hpp"

namespace segmap::localization {

LoopCloser::LoopCloser(const LoopCloserConfig& config, const LocalizerConfig& localizer,
                       const segmentation::SegmentationPipelineConfig& segmentation,
                       const recognition::SegmentMapConfig& map, const PoseGraphConfig& pose_graph,
                       SegmentDescriber& describer)
    : config_(config),
      localizer_(localizer, segmentation, describer, 0, map.keep_points),
      map_(describer.dim(), map),
      graph_(pose_graph) {
  config::validate(config_);
  config::validate(pose_graph);
  config::validate(map);
}

LoopCloserReport LoopCloser::process(const PointCloud& points, const std::vector<PointLabel>& labels,
                                     const Pose& T_odom_sensor, double time, std::size_t frame) {
  using Clock = std::chrono::steady_clock;
  LoopCloserReport rep;
  localizer_.process(points, labels, T_odom_sensor, time, frame);
  rep.node = odometry_.empty() ? graph_.add_pose(T_odom_sensor)
                               : graph_.add_pose_with_odometry(odometry_.back().inverse() * T_odom_sensor);
  odometry_.push_back(T_odom_sensor);
  node_of_frame_[frame] = rep.node;

  auto t0 = Clock::now();
  for (auto& s : localizer_.take_completed()) map_.insert(std::move(s.segment), s.descriptor);
  rep.map_update_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();

  rep.localization = localizer_.localize(map_, time, /*time_filter=*/true);
  rep.timings = localizer_.timings();
  const bool gap_ok = !any_closure_ || rep.node >= last_closure_node_ + static_cast<std::size_t>(config_.min_scans_between_closures);
  if (rep.localization.accepted && gap_ok) {
    const auto it = node_of_frame_.find(static_cast<std::size_t>(rep.localization.map_anchor_frame));
    if (it != node_of_frame_.end()) {
      rep.anchor_node = it->second;
      rep.T_anchor_node = odometry_[rep.anchor_node].inverse() * rep.localization.T_map_local * T_odom_sensor;
      if (config_.max_correction_fraction > 0) {
        double path = 0;
        for (std::size_t k = rep.anchor_node + 1; k <= rep.node; ++k)
          path += (odometry_[k].translation() - odometry_[k - 1].translation()).norm();
        const Pose current = graph_.pose(rep.anchor_node).inverse() * graph_.pose(rep.node);
        const double correction = (current.translation() - rep.T_anchor_node.translation()).norm();
        if (correction > config_.max_correction_floor_m + config_.max_correction_fraction * path) {
          rep.closure_gated = true;
          return rep;
        }
      }
      graph_.add_loop_closure(rep.anchor_node, rep.node, rep.T_anchor_node);
      rep.closure_added = true;
      any_closure_ = true;
      last_closure_node_ = rep.node;
      if (++pending_closures_ >= static_cast<std::size_t>(config_.optimize_every_n_closures)) {
        t0 = Clock::now();
        graph_.optimize();
        pending_closures_ = 0;
        rep.pose_graph_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
      }
    }
  }
  return rep;
}

void LoopCloser::finish() {
  if (pending_closures_ > 0) {
    graph_.optimize();
    pending_closures_ = 0;
  }
  localizer_.flush();
  for (auto& s : localizer_.take_completed()) map_.insert(std::move(s.segment), s.descriptor);
}

}  // namespace segmap::localization
