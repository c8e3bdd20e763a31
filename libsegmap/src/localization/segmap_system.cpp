#include "segmap/localization/segmap_system.hpp"
#include "segmap/common/pose_math.hpp"
#include "segmap/common/timing.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "segmap/common/error.hpp"
#include "segmap/config/fields.hpp"

namespace segmap::localization {

namespace {
constexpr std::uint16_t kDriveSource = 0;  // map-query map scans and online drives
constexpr std::uint16_t kQuerySource = 1;  // map-query queries
}  // namespace

SegMapSystem::SegMapSystem(const SegMapSystemConfig& config, description::SegmentDescriber& describer, int evaluate_down_to,
                           std::optional<recognition::SegmentMap> prior)
    : config_(config),
      describer_(&describer),
      online_(config.mode == "online"),
      map_(prior ? std::move(*prior) : recognition::SegmentMap(describer.dim(), config.map)),
      closer_(config.loop_closure, config.pose_graph) {
  config::validate(config_);
  if (map_.descriptor_dim() != describer.dim())
    throw InputError("the prior map's descriptors have " + std::to_string(map_.descriptor_dim()) + " values, the '" +
                     describer.name() + "' describer gives " + std::to_string(describer.dim()));
  if (online_ || config_.map_scans > 0)
    mapper_ = std::make_unique<Localizer>(config_.localizer, config_.segmentation, describer, kDriveSource,
                                          config_.map.keep_points);
  if (!online_) {
    LocalizerConfig q = config_.localizer;
    if (evaluate_down_to > 0) q.verification.min_consistent = std::min(q.verification.min_consistent, evaluate_down_to);
    query_ = std::make_unique<Localizer>(q, config_.segmentation, describer, kQuerySource, config_.map.keep_points);
  }
}

SegMapSystem::~SegMapSystem() = default;

std::size_t SegMapSystem::rejected_vehicles() const {
  return mapper_ ? mapper_->rejected_vehicles() : mapper_rejected_;
}

VerificationStats SegMapSystem::verification_stats() const {
  VerificationStats s = mapper_verification_;
  if (mapper_) s += mapper_->verification_stats();
  if (query_) s += query_->verification_stats();
  return s;
}

std::size_t SegMapSystem::insert_completed(Localizer& loc, bool correct) {
  std::size_t n = 0;
  for (auto& d : loc.take_completed()) {
    std::size_t node = 0;
    if (correct && closer_.node_of_frame(static_cast<std::size_t>(d.segment.frame), node)) {
      // Described in the odometry frame at O_k; the map holds scan k at placed_[k].
      const Pose C = placed_[node] * closer_.odometry()[node].inverse();
      d.segment.centroid = C * d.segment.centroid;
      const Eigen::Matrix3f R = C.linear().cast<float>();
      const Eigen::Vector3f t = C.translation().cast<float>();
      for (auto& p : d.segment.points) p = R * p + t;
    }
    n += map_.insert(std::move(d.segment), d.descriptor).inserted ? 1 : 0;
  }
  return n;
}

std::size_t SegMapSystem::apply_correction() {
  const PoseList now = closer_.poses();
  PoseList delta(now.size());
  std::vector<std::uint8_t> moves(now.size(), 0);
  for (std::size_t k = 0; k < now.size(); ++k) {
    delta[k] = now[k] * placed_[k].inverse();
    moves[k] = delta[k].isApprox(Pose::Identity(), 1e-15) ? 0 : 1;
  }
  const std::size_t moved = map_.transform_entries([&](const recognition::MapEntry& e, Pose& d) {
    std::size_t node = 0;
    if (e.source != kDriveSource || !closer_.node_of_frame(static_cast<std::size_t>(e.frame), node) || !moves[node])
      return false;
    d = delta[node];
    return true;
  });
  placed_ = now;
  segments_moved_ += moved;
  return moved;
}

void SegMapSystem::finish_map() {
  if (online_ || map_finished_) return;
  map_finished_ = true;
  if (!mapper_) return;
  mapper_->flush();
  insert_completed(*mapper_, false);
  mapper_rejected_ = mapper_->rejected_vehicles();
  mapper_verification_ = mapper_->verification_stats();
  mapper_.reset();
}

void SegMapSystem::finish() {
  if (finished_) return;
  finished_ = true;
  if (!online_) {
    finish_map();
    return;
  }
  const bool optimized = closer_.finish();
  if (config_.correct_map) {
    if (optimized) apply_correction();
    mapper_->flush();
    insert_completed(*mapper_, true);
    return;
  }
  // The map is in the odometry frame: move it once, by P_k O_k^-1, into the corrected frame.
  mapper_->flush();
  insert_completed(*mapper_, false);
  placed_ = closer_.odometry();
  apply_correction();
}

ScanReport SegMapSystem::process(const ScanInput& in) {
  if (finished_) throw InputError("SegMapSystem::process after finish()");
  if (!in.points) throw InputError("SegMapSystem::process: no points");
  if (!in.T_odom_sensor.matrix().allFinite() || !std::isfinite(in.time))
    throw InputError("SegMapSystem::process: frame " + std::to_string(in.frame) + " has a non-finite pose or time");
  static const std::vector<PointLabel> kNoLabels;
  const std::vector<PointLabel>& labels = in.labels ? *in.labels : kNoLabels;
  ScanReport rep;
  rep.index = scans_++;
  rep.frame = in.frame;
  rep.empty_scan = in.points->empty();

  if (!online_) {
    const bool is_map = rep.index < static_cast<std::size_t>(config_.map_scans);
    if (is_map) {
      rep.role = ScanRole::kMap;
      mapper_->process(*in.points, labels, in.T_odom_sensor, in.time, in.frame);
      const auto t0 = Clock::now();
      rep.segments_inserted = insert_completed(*mapper_, false);
      rep.map_update_ms = ms_since(t0);
      rep.timings = mapper_->timings();
      rep.T_world_sensor = in.T_odom_sensor;
      return rep;
    }
    finish_map();
    rep.role = ScanRole::kQuery;
    query_->process(*in.points, labels, in.T_odom_sensor, in.time, in.frame);
    if (!rep.empty_scan) rep.localization = query_->localize(map_, in.time, /*time_filter=*/false);
    rep.timings = query_->timings();
    const auto& r = rep.localization;
    rep.localized =
        r.accepted && r.clique_size >= static_cast<std::size_t>(config_.localizer.verification.min_consistent);
    rep.T_world_sensor = r.accepted ? r.T_map_local * in.T_odom_sensor : in.T_odom_sensor;
    if (r.accepted && in.T_true) {
      rep.has_error = true;
      rep.error_m = (rep.T_world_sensor.translation() - in.T_true->translation()).norm();
      rep.rotation_error_deg = rotation_angle_deg(rep.T_world_sensor, *in.T_true);
    }
    return rep;
  }

  // Online: segment and describe, add the node, extend the map, localize, close, correct.
  rep.role = ScanRole::kOnline;
  mapper_->process(*in.points, labels, in.T_odom_sensor, in.time, in.frame);
  rep.node = closer_.add_scan(in.T_odom_sensor, in.frame);
  placed_.push_back(closer_.graph().pose(rep.node));
  truth_.push_back(in.T_true);

  auto t0 = Clock::now();
  rep.segments_inserted = insert_completed(*mapper_, config_.correct_map);
  rep.map_update_ms = ms_since(t0);

  if (!rep.empty_scan) rep.localization = mapper_->localize(map_, in.time, /*time_filter=*/true);
  rep.timings = mapper_->timings();
  rep.localized = rep.localization.accepted;
  rep.closure = closer_.close(rep.localization, config_.correct_map);
  rep.pose_graph_ms = rep.closure.pose_graph_ms;
  if (rep.closure.added || rep.closure.gated) rep.anchor_frame = closer_.frame_of_node(rep.closure.anchor_node);
  if (rep.closure.optimized && config_.correct_map) {
    t0 = Clock::now();
    rep.segments_moved = apply_correction();
    rep.map_update_ms += ms_since(t0);
  }
  if (rep.closure.added && truth_[rep.closure.anchor_node] && in.T_true) {
    const Pose truth = truth_[rep.closure.anchor_node]->inverse() * *in.T_true;
    rep.has_error = true;
    rep.error_m = (truth.inverse() * rep.closure.T_anchor_node).translation().norm();
    rep.rotation_error_deg = rotation_angle_deg(truth, rep.closure.T_anchor_node);
  }
  rep.T_world_sensor = closer_.graph().pose(rep.node);
  return rep;
}

}  // namespace segmap::localization
