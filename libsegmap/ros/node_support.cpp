#include "node_support.hpp"

#include <algorithm>
#include <cmath>

namespace segmap::ros_node {

bool StampedPoseBuffer::push(std::int64_t stamp_ns, const Pose& pose) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!poses_.empty() && stamp_ns <= poses_.back().first) return false;
    poses_.emplace_back(stamp_ns, pose);
    while (poses_.size() > capacity_) poses_.pop_front();
  }
  arrived_.notify_all();
  return true;
}

std::optional<Pose> StampedPoseBuffer::lookup(std::int64_t t) const {
  if (poses_.empty() || t < poses_.front().first || t > poses_.back().first) return std::nullopt;
  const auto it = std::lower_bound(poses_.begin(), poses_.end(), t,
                                   [](const std::pair<std::int64_t, Pose>& p, std::int64_t s) { return p.first < s; });
  if (it->first == t) return it->second;  // exact: the pose as given
  const auto& b = *it;
  const auto& a = *(it - 1);
  const double s = double(t - a.first) / double(b.first - a.first);
  return interpolate_pose(a.second, b.second, s);
}

std::optional<Pose> StampedPoseBuffer::pose_at(std::int64_t stamp_ns) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return lookup(stamp_ns);
}

std::optional<Pose> StampedPoseBuffer::wait_for(std::int64_t stamp_ns, std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  arrived_.wait_for(lock, timeout,
                    [&] { return cancelled_ || (!poses_.empty() && poses_.back().first >= stamp_ns); });
  return lookup(stamp_ns);
}

void StampedPoseBuffer::cancel() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    cancelled_ = true;
  }
  arrived_.notify_all();
}

std::size_t StampedPoseBuffer::size() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return poses_.size();
}

std::optional<std::int64_t> StampedPoseBuffer::newest() const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (poses_.empty()) return std::nullopt;
  return poses_.back().first;
}

Pose interpolate_pose(const Pose& a, const Pose& b, double s) {
  const Eigen::Quaterniond qa(a.linear()), qb(b.linear());
  Pose p = Pose::Identity();
  p.linear() = qa.slerp(s, qb).normalized().toRotationMatrix();
  p.translation() = (1.0 - s) * a.translation() + s * b.translation();
  return p;
}

PoseList corrections(const localization::SegMapSystem& system) {
  const PoseList est = system.poses();
  const PoseList& od = system.odometry();
  PoseList c(est.size());
  for (std::size_t k = 0; k < est.size(); ++k) c[k] = est[k] * od[k].inverse();
  return c;
}

bool map_in_odometry_frame(const localization::SegMapSystem& system, bool finished) {
  // correct_map: the map follows every optimisation, and the graph's estimates change only there.
  return system.online() && !system.config().correct_map && !finished;
}

Pose entry_correction(const localization::SegMapSystem& system, const PoseList& corr, bool in_odometry_frame,
                      std::uint32_t slot) {
  if (!in_odometry_frame) return Pose::Identity();
  std::size_t node = 0;
  const recognition::SegmentMap& map = system.map();
  if (map.source(slot) != 0 || !system.loop_closer().node_of_frame(static_cast<std::size_t>(map.entry(slot).frame), node) ||
      node >= corr.size())
    return Pose::Identity();
  return corr[node];
}

recognition::SegmentMap corrected_map_copy(const localization::SegMapSystem& system, bool finished) {
  const recognition::SegmentMap& map = system.map();
  const bool odom = map_in_odometry_frame(system, finished);
  const PoseList corr = odom ? corrections(system) : PoseList{};
  std::vector<std::uint32_t> keep;
  std::vector<recognition::MapSegment> segments;
  for (std::uint32_t slot = 0; slot < map.slots(); ++slot) {
    if (!map.alive(slot)) continue;
    keep.push_back(slot);
    recognition::MapSegment s = map.segment(slot);
    const Pose C = entry_correction(system, corr, odom, slot);
    s.centroid = C * s.centroid;
    const Eigen::Matrix3f R = C.linear().cast<float>();
    const Eigen::Vector3f t = C.translation().cast<float>();
    for (auto& p : s.points) p = R * p + t;
    segments.push_back(std::move(s));
  }
  return recognition::SegmentMap::from_entries(std::move(segments), map.index().subset(keep), map.config());
}

std::size_t MapSnapshot::total_points() const {
  std::size_t n = 0;
  for (const auto& p : points) n += p.size();
  return n;
}

MapSnapshot corrected_map_snapshot(const localization::SegMapSystem& system, bool finished, bool with_points,
                                   bool with_descriptors) {
  const recognition::SegmentMap& map = system.map();
  const bool odom = map_in_odometry_frame(system, finished);
  const PoseList corr = odom ? corrections(system) : PoseList{};
  MapSnapshot out;
  std::vector<std::uint32_t> slots;
  for (std::uint32_t slot = 0; slot < map.slots(); ++slot) {
    if (!map.alive(slot)) continue;
    slots.push_back(slot);
    const Pose C = entry_correction(system, corr, odom, slot);
    const recognition::MapEntry e = map.entry(slot);
    out.ids.push_back(e.id);
    out.centroids.push_back(C * e.centroid);
    out.classes.push_back(e.semantic_class);
    std::vector<Eigen::Vector3f> pts;
    if (with_points) {
      const auto& src = map.points(slot);
      pts.reserve(src.size());
      const Eigen::Matrix3f R = C.linear().cast<float>();
      const Eigen::Vector3f t = C.translation().cast<float>();
      for (const auto& p : src) pts.push_back(R * p + t);
    }
    out.points.push_back(std::move(pts));
  }
  if (with_descriptors) {
    out.descriptors.resize(map.descriptor_dim(), static_cast<Eigen::Index>(slots.size()));
    for (std::size_t i = 0; i < slots.size(); ++i)
      out.descriptors.col(static_cast<Eigen::Index>(i)) = map.descriptor(slots[i]);
  }
  return out;
}

std::size_t drop_nonfinite(PointCloud& points, std::vector<float>& point_times) {
  const bool times = point_times.size() == points.size();
  std::size_t w = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const PointXYZI& p = points[i];
    if (!(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z) && std::isfinite(p.intensity) &&
          (!times || std::isfinite(point_times[i]))))
      continue;
    points[w] = p;
    if (times) point_times[w] = point_times[i];
    ++w;
  }
  const std::size_t dropped = points.size() - w;
  points.resize(w);
  if (times) point_times.resize(w);
  return dropped;
}

std::vector<float> revolution_fractions(const std::vector<float>& t) {
  std::vector<float> tau(t.size(), 0.5f);
  if (t.empty()) return tau;
  const auto [lo, hi] = std::minmax_element(t.begin(), t.end());
  const float t0 = *lo, span = *hi - *lo;
  if (span > 0.0f)
    for (std::size_t i = 0; i < t.size(); ++i) tau[i] = (t[i] - t0) / span;
  return tau;
}

}  // namespace segmap::ros_node
