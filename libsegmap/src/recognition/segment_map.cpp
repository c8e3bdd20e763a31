#include "segmap/recognition/segment_map.hpp"

#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>

#include "segmap/common/error.hpp"

namespace segmap::recognition {

namespace {
// The map numbers frames in 32 bits (frames_).
void require_32bit_frame(const MapSegment& segment) {
  if (segment.frame > std::numeric_limits<std::uint32_t>::max())
    throw InputError("SegmentMap: segment " + std::to_string(segment.id) + " has frame " +
                     std::to_string(segment.frame) + ", above the map's 32-bit frame numbers");
}
}  // namespace

SegmentMap::SegmentMap(int descriptor_dim, SegmentMapConfig config)
    : config_(config), index_(descriptor_dim, config.index, config.descriptors) {}

SegmentMap SegmentMap::from_entries(std::vector<MapSegment> entries, DescriptorIndex descriptors, SegmentMapConfig config) {
  if (entries.size() != descriptors.size())
    throw InputError("SegmentMap::from_entries: " + std::to_string(entries.size()) + " segments for " +
                     std::to_string(descriptors.size()) + " descriptors");
  ApproximateIndex index = ApproximateIndex::from_exact(std::move(descriptors), config.index);
  return from_entries(std::move(entries), std::move(index), std::move(config));
}

SegmentMap SegmentMap::from_entries(std::vector<MapSegment> entries, ApproximateIndex index, SegmentMapConfig config) {
  if (entries.size() != index.size() || index.removed() != 0)
    throw InputError("SegmentMap::from_entries: " + std::to_string(entries.size()) + " segments for " +
                     std::to_string(index.size()) + " descriptors (" + std::to_string(index.removed()) + " removed)");
  SegmentMap map(index.dim(), config);
  map.config_.descriptors = index.exact_config();
  map.config_.index = index.config();
  map.index_ = std::move(index);
  for (std::size_t i = 0; i < entries.size(); ++i) map.append(std::move(entries[i]), static_cast<std::uint32_t>(i));
  return map;
}

MapEntry SegmentMap::entry(std::uint32_t index) const {
  MapEntry e;
  e.id = ids_[index];
  e.centroid = centroids_.point(index);
  e.frame = frames_[index];
  e.time = times_[index];
  e.semantic_class = classes_[index];
  e.source = sources_[index];
  e.num_points = num_points_[index];
  return e;
}

const std::vector<Eigen::Vector3f>& SegmentMap::points(std::uint32_t index) const {
  static const std::vector<Eigen::Vector3f> none;
  return index < points_.size() ? points_[index] : none;
}

const std::vector<std::uint64_t>& SegmentMap::observed_frames(std::uint32_t index) const {
  static const std::vector<std::uint64_t> none;
  return index < observed_.size() ? observed_[index] : none;
}

MapSegment SegmentMap::fields(std::uint32_t index) const {
  const MapEntry e = entry(index);
  MapSegment m;
  m.id = e.id;
  m.centroid = e.centroid;
  m.frame = e.frame;
  m.time = e.time;
  m.semantic_class = e.semantic_class;
  m.source = e.source;
  m.num_points = e.num_points;
  return m;
}

MapSegment SegmentMap::segment(std::uint32_t index) const {
  MapSegment m = fields(index);
  m.points = points(index);
  m.observed_frames = observed_frames(index);
  return m;
}

void SegmentMap::append(MapSegment segment, std::uint32_t slot) {
  require_32bit_frame(segment);
  if (slot != ids_.size())
    throw std::logic_error("SegmentMap::append: slot " + std::to_string(slot) + " after " +
                           std::to_string(ids_.size()) + " slots");
  const std::uint32_t kd = centroids_.add(segment.centroid);
  if (kd != slot) throw std::logic_error("SegmentMap: centroid index out of step with the slots");
  ids_.push_back(segment.id);
  times_.push_back(segment.time);
  frames_.push_back(static_cast<std::uint32_t>(segment.frame));
  num_points_.push_back(segment.num_points);
  classes_.push_back(segment.semantic_class);
  sources_.push_back(segment.source);
  alive_.push_back(1);
  if (config_.keep_points && !segment.points.empty()) {
    points_.resize(slot + 1);
    points_[slot] = std::move(segment.points);
  }
  if (config_.keep_points && !segment.observed_frames.empty()) {
    observed_.resize(slot + 1);
    observed_[slot] = std::move(segment.observed_frames);
  }
  ++live_;
}

SegmentMap::InsertResult SegmentMap::insert(MapSegment segment, const Eigen::Ref<const Eigen::VectorXf>& descriptor) {
  if (index_.size() == 0 && index_.dim() == 0)
    index_ = ApproximateIndex(static_cast<int>(descriptor.size()), config_.index, config_.descriptors);
  if (descriptor.size() != index_.dim())
    throw InputError("SegmentMap::insert: descriptor of " + std::to_string(descriptor.size()) +
                     " values into a map of dimension " + std::to_string(index_.dim()));
  require_32bit_frame(segment);  // before the index takes its descriptor
  InsertResult res;
  std::vector<std::uint32_t> dups;
  if (config_.duplicate_distance_m > 0) {
    for (std::uint32_t slot : centroids_.radius(segment.centroid, config_.duplicate_distance_m)) {
      if (config_.duplicate_time_window_s > 0 && std::abs(times_[slot] - segment.time) > config_.duplicate_time_window_s)
        continue;
      if (num_points_[slot] > segment.num_points) return res;  // a more complete one is kept
      dups.push_back(slot);
    }
  }
  for (std::uint32_t slot : dups) {
    alive_[slot] = 0;
    index_.remove(slot);  // masked (O(1)); dropped from the index at compaction
    if (slot < points_.size()) std::vector<Eigen::Vector3f>().swap(points_[slot]);
    if (slot < observed_.size()) std::vector<std::uint64_t>().swap(observed_[slot]);
    centroids_.remove(slot);
    --live_;
    ++res.replaced;
  }
  append(std::move(segment), index_.add(descriptor));
  res.inserted = true;
  if (slots() - live_ > std::max<std::size_t>(1024, live_)) compact();
  return res;
}

std::vector<std::vector<Neighbor>> SegmentMap::knn(const DescriptorMatrix& queries, std::size_t k,
                                                   const std::vector<std::uint8_t>& allowed) const {
  if (!allowed.empty() && allowed.size() != alive_.size())
    throw InputError("SegmentMap::knn: 'allowed' has " + std::to_string(allowed.size()) + " flags for " +
                     std::to_string(alive_.size()) + " slots");
  // The index masks the replaced slots itself (removed there as here).
  return index_.knn(queries, k, allowed);
}

std::vector<std::uint32_t> SegmentMap::within(const Eigen::Vector3d& p, double radius) const {
  return centroids_.radius(p, radius);
}

std::size_t SegmentMap::transform_entries(const std::function<bool(const MapEntry&, Pose& delta)>& delta_of) {
  std::size_t moved = 0;
  Pose delta = Pose::Identity();
  std::vector<Eigen::Vector3d> centroid(slots());
  for (std::uint32_t i = 0; i < slots(); ++i) {
    centroid[i] = centroids_.point(i);
    if (!alive_[i]) continue;
    delta.setIdentity();
    if (!delta_of(entry(i), delta)) continue;
    centroid[i] = delta * centroid[i];
    if (i < points_.size()) {
      const Eigen::Matrix3f R = delta.linear().cast<float>();
      const Eigen::Vector3f t = delta.translation().cast<float>();
      for (auto& p : points_[i]) p = R * p + t;
    }
    ++moved;
  }
  if (moved == 0) return 0;
  // A fresh centroid index, every slot in order so that its ids stay the slots; dead ones removed.
  CentroidIndex fresh;
  for (std::uint32_t i = 0; i < slots(); ++i) fresh.add(centroid[i]);
  for (std::uint32_t i = 0; i < slots(); ++i)
    if (!alive_[i]) fresh.remove(i);
  centroids_ = std::move(fresh);
  return moved;
}

void SegmentMap::compact() {
  // Survivors keep their descriptors as stored (int8: the same codes and quantiser; FAISS: the same
  // codes in the same lists, renumbered).
  std::vector<std::uint32_t> keep;
  std::vector<MapSegment> entries;
  for (std::uint32_t i = 0; i < slots(); ++i)
    if (alive_[i]) {
      keep.push_back(i);
      MapSegment m = fields(i);
      if (i < points_.size()) m.points = std::move(points_[i]);  // moved, not copied: this map is replaced
      if (i < observed_.size()) m.observed_frames = std::move(observed_[i]);
      entries.push_back(std::move(m));
    }
  *this = from_entries(std::move(entries), index_.subset(keep), config_);
}

MapSizeReport SegmentMap::size_report() const {
  MapSizeReport r;
  for (std::size_t i = 0; i < slots(); ++i) {
    if (!alive_[i]) continue;
    ++r.segments;
    r.raw_point_bytes += std::size_t{12} * num_points_[i];
  }
  r.descriptor_bytes = r.segments * (index_.bytes_per_descriptor() + 36);
  r.index_bytes = index_.memory_bytes();
  return r;
}

std::size_t SegmentMap::memory_bytes() const {
  std::size_t bytes = sizeof(*this) + ids_.capacity() * sizeof(std::uint64_t) + times_.capacity() * sizeof(double) +
                      (frames_.capacity() + num_points_.capacity()) * sizeof(std::uint32_t) +
                      (classes_.capacity() + sources_.capacity()) * sizeof(std::uint16_t) + alive_.capacity() +
                      points_.capacity() * sizeof(std::vector<Eigen::Vector3f>) +
                      observed_.capacity() * sizeof(std::vector<std::uint64_t>);
  for (const auto& p : points_) bytes += p.capacity() * sizeof(Eigen::Vector3f);
  for (const auto& o : observed_) bytes += o.capacity() * sizeof(std::uint64_t);
  bytes += centroids_.memory_bytes();
  return bytes + index_.memory_bytes();
}

}  // namespace segmap::recognition
