#include "segmap/segmentation/pipeline.hpp"
#include "segmap/common/timing.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <unordered_set>

#include "segmap/common/error.hpp"
#include "segmap/config/fields.hpp"

namespace segmap::segmentation {

const char* track_end_name(TrackEnd e) {
  switch (e) {
    case TrackEnd::kLeftMap: return "left-map";
    case TrackEnd::kMerged: return "merged";
    case TrackEnd::kFlushed: return "flushed";
    case TrackEnd::kStoppedGrowing: return "stopped-growing";
  }
  return "unknown";
}

std::unique_ptr<IncrementalSegmenter> make_segmenter(const SegmentationPipelineConfig& config) {
  if (config.segmenter == "euclidean")
    return std::make_unique<EuclideanSegmenter>(config.euclidean, config.local_map.voxel_size_m);
  if (config.segmenter == "smoothness")
    return std::make_unique<SmoothnessSegmenter>(config.smoothness, config.local_map.voxel_size_m);
  throw ConfigError("segmenter '" + config.segmenter + "' is not one of: euclidean smoothness");
}

SegmentationPipeline::SegmentationPipeline(const SegmentationPipelineConfig& config)
    : config_(config),
      map_((config::validate(config), config.local_map)),
      segmenter_(make_segmenter(config)),
      ground_(config.ground_removal) {}

SegmentationPipeline::~SegmentationPipeline() = default;
SegmentationPipeline::SegmentationPipeline(SegmentationPipeline&&) noexcept = default;
SegmentationPipeline& SegmentationPipeline::operator=(SegmentationPipeline&&) noexcept = default;

void SegmentationPipeline::fill_points(const Segment& s, std::vector<Eigen::Vector3f>& pts,
                                       std::vector<PointLabel>& labels, Eigen::Vector3d& centroid) const {
  pts.clear();
  labels.clear();
  pts.reserve(s.voxels.size());
  if (have_labels_) labels.reserve(s.voxels.size());
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (mapping::VoxelId v : s.voxels) {
    const mapping::Voxel& vx = map_.voxel(v);
    pts.push_back(vx.mean);
    sum += vx.mean.cast<double>();
    if (have_labels_) labels.push_back(PointLabel::decode(vx.label));
  }
  centroid = s.voxels.empty() ? Eigen::Vector3d::Zero() : Eigen::Vector3d(sum / static_cast<double>(s.voxels.size()));
}

Observation SegmentationPipeline::observe(const Segment& s, const Pose& pose, double time, std::size_t frame) const {
  Observation o;
  o.frame = frame;
  o.scan_index = scan_index_;
  o.time = time;
  o.robot_pose = pose;
  fill_points(s, o.points, o.labels, o.centroid);
  return o;
}

void SegmentationPipeline::complete(SegmentId id, TrackEnd end, SegmentId into, std::size_t frame,
                                    std::vector<Track>& out) {
  auto it = open_.find(id);
  if (it == open_.end()) return;
  Track t = std::move(it->second.track);
  open_.erase(it);
  t.end = end;
  t.merged_into = into;
  t.completed_frame = frame;
  if (const Segment* s = segments_.find(id)) t.final_size = s->voxels.size();
  out.push_back(std::move(t));
}

const ScanResult& SegmentationPipeline::process(const PointCloud& points, const std::vector<PointLabel>& labels,
                                                const Pose& T_w_sensor, double time, std::size_t frame) {
  if (!labels.empty() && labels.size() != points.size())
    throw InputError("segmentation: scan " + std::to_string(frame) + " has " + std::to_string(labels.size()) +
                     " labels for " + std::to_string(points.size()) + " points");
  if (!T_w_sensor.matrix().allFinite())
    throw InputError("segmentation: scan " + std::to_string(frame) + " has a non-finite pose");
  for (std::size_t k = 0; k < points.size(); ++k)
    if (!points[k].xyz().allFinite())
      throw InputError("segmentation: scan " + std::to_string(frame) + " has a non-finite point (index " +
                       std::to_string(k) + "); drop such returns before (the KITTI reader does)");
  if (!labels.empty()) have_labels_ = true;
  ScanResult& r = result_;
  r = ScanResult{};
  r.frame = frame;
  r.input_points = points.size();
  const auto f32 = static_cast<std::uint32_t>(frame);

  // 1. ground
  auto t0 = Clock::now();
  r.ground_mask = ground_.detect(points);
  r.ground_points = static_cast<std::size_t>(std::count(r.ground_mask.begin(), r.ground_mask.end(), 1));
  r.ground_ms = ms_since(t0);

  // 2. local map: what left the radius around the new position goes, then the scan comes in
  t0 = Clock::now();
  const Eigen::Vector3d c = T_w_sensor.translation();
  const double R = config_.local_map.radius_m;
  const double R2 = R * R;
  std::vector<SegmentId> leaving;
  {
    std::unordered_set<SegmentId> seen;
    std::vector<mapping::VoxelId> loose;
    map_.for_each([&](mapping::VoxelId id, const mapping::Voxel& v) {
      const Eigen::Vector3f p = map_.center_of(v.key);
      const double dx = p.x() - c.x(), dy = p.y() - c.y();
      if (dx * dx + dy * dy <= R2) return;
      if (v.segment == mapping::kNoSegment)
        loose.push_back(id);
      else if (seen.insert(v.segment).second)
        leaving.push_back(v.segment);
    });
    for (mapping::VoxelId id : loose) map_.remove(id);
    std::sort(leaving.begin(), leaving.end());
    for (SegmentId id : leaving) {
      complete(id, TrackEnd::kLeftMap, 0, frame, r.completed);
      finished_.erase(id);
      segments_.remove_with_voxels(id, map_);
    }
  }
  world_.clear();
  world_labels_.clear();
  const Eigen::Matrix3f Rm = T_w_sensor.linear().cast<float>();
  const Eigen::Vector3f tv = T_w_sensor.translation().cast<float>();
  const float min_r2 = static_cast<float>(config_.min_range_m * config_.min_range_m);
  for (std::size_t k = 0; k < points.size(); ++k) {
    if (r.ground_mask[k]) continue;
    const Eigen::Vector3f ps = points[k].xyz();
    if (ps.squaredNorm() < min_r2) continue;
    const Eigen::Vector3f pw = Rm * ps + tv;
    // Test the voxel's centre, as the removal does: a point never enters a voxel that would
    // leave the map straight away.
    const Eigen::Vector3f vc = map_.center_of(map_.key_of(pw));
    const double dx = vc.x() - c.x(), dy = vc.y() - c.y();
    if (dx * dx + dy * dy > R2) continue;
    world_.push_back(pw);
    if (!labels.empty()) world_labels_.push_back(labels[k].encode());
  }
  r.inserted_points = world_.size();
  newly_active_.clear();
  map_.insert(world_, labels.empty() ? nullptr : &world_labels_, f32, newly_active_);
  r.newly_active_voxels = newly_active_.size();
  r.map_ms = ms_since(t0);

  // 3. segmentation
  t0 = Clock::now();
  segmenter_->update(map_, newly_active_, segments_, frame, r.merges);
  r.segmentation_ms = ms_since(t0);

  // 4. tracks: merged-away tracks end; grown segments are observed
  t0 = Clock::now();
  for (const MergeEvent& e : r.merges) {
    complete(e.from, TrackEnd::kMerged, e.into, frame, r.completed);
    // A finished segment that absorbs another stays finished; the absorbed id is gone.
    finished_.erase(e.from);
  }
  const auto lo = static_cast<std::size_t>(config_.tracks.min_segment_points);
  const auto hi = static_cast<std::size_t>(config_.tracks.max_segment_points);
  for (const auto& [id, s] : segments_.all()) {
    const std::size_t n = s.voxels.size();
    if (n >= lo && n <= hi) ++r.num_reportable_segments;
    if (s.last_grown_frame != frame || n < lo) continue;
    if (finished_.count(id)) continue;
    auto it = open_.find(id);
    if (it != open_.end()) it->second.last_growth_scan = scan_index_;
    if (n > hi) {
      if (it != open_.end()) it->second.track.exceeded_max_size = true;
      continue;
    }
    if (it == open_.end()) {
      OpenTrack& ot = open_[id];
      ot.track.id = id;
      ot.last_growth_scan = scan_index_;
      ot.track.observations.push_back(observe(s, T_w_sensor, time, frame));
      ot.last_size = n;
      ++r.new_observations;
    } else if (static_cast<double>(n) >=
               static_cast<double>(it->second.last_size) * (1.0 + config_.tracks.observation_growth)) {
      if (n == it->second.last_size) continue;  // growth 0: only on real growth
      it->second.track.observations.push_back(observe(s, T_w_sensor, time, frame));
      it->second.last_size = n;
      ++r.new_observations;
    }
  }
  if (config_.tracks.complete_after_scans > 0) {
    const auto quiet = static_cast<std::size_t>(config_.tracks.complete_after_scans);
    std::vector<SegmentId> stopped;
    for (const auto& [id, ot] : open_)
      if (scan_index_ - ot.last_growth_scan >= quiet) stopped.push_back(id);
    std::sort(stopped.begin(), stopped.end());
    for (SegmentId id : stopped) {
      complete(id, TrackEnd::kStoppedGrowing, 0, frame, r.completed);
      finished_.insert(id);
    }
  }
  r.tracks_ms = ms_since(t0);
  r.num_voxels = map_.num_voxels();
  r.num_segments = segments_.size();
  ++scan_index_;
  return r;
}

std::vector<Track> SegmentationPipeline::flush() {
  std::vector<Track> out;
  std::vector<SegmentId> ids;
  for (const auto& kv : open_) ids.push_back(kv.first);
  std::sort(ids.begin(), ids.end());
  const std::size_t frame = result_.frame;
  for (SegmentId id : ids) complete(id, TrackEnd::kFlushed, 0, frame, out);
  segments_.clear();
  map_.clear();
  open_.clear();
  finished_.clear();
  return out;
}

std::vector<SegmentSnapshot> SegmentationPipeline::segments() const {
  std::vector<SegmentSnapshot> out;
  const auto lo = static_cast<std::size_t>(config_.tracks.min_segment_points);
  const auto hi = static_cast<std::size_t>(config_.tracks.max_segment_points);
  for (const auto& [id, s] : segments_.all()) {
    if (s.voxels.size() < lo || s.voxels.size() > hi) continue;
    SegmentSnapshot snap;
    snap.id = id;
    fill_points(s, snap.points, snap.labels, snap.centroid);
    out.push_back(std::move(snap));
  }
  std::sort(out.begin(), out.end(), [](const SegmentSnapshot& a, const SegmentSnapshot& b) { return a.id < b.id; });
  return out;
}

}  // namespace segmap::segmentation
