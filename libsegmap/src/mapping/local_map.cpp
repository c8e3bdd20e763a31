#include "segmap/mapping/local_map.hpp"

#include <cmath>
#include <string>

#include "segmap/common/error.hpp"
#include "segmap/config/fields.hpp"

namespace segmap::mapping {

namespace {
// Start sizes that a KITTI local map (50 m, 0.1 m voxels: 100-300 k voxels) fills without
// rehashing or reallocating on its first scans; larger maps grow by doubling.
constexpr std::size_t kInitialSlots = 1u << 19;
constexpr std::size_t kInitialVoxels = 1u << 17;
}  // namespace

LocalMap::LocalMap(const LocalMapConfig& config)
    : config_((config::validate(config), config)), index_(kInitialSlots) {
  inv_voxel_ = static_cast<float>(1.0 / config_.voxel_size_m);
  voxels_.reserve(kInitialVoxels);
}

VoxelKey LocalMap::key_of(const Eigen::Vector3f& p) const {
  const Eigen::Vector3f g = p * inv_voxel_;
  constexpr float lim = static_cast<float>(1 << 20) - 1.f;
  if (!(std::abs(g.x()) < lim && std::abs(g.y()) < lim && std::abs(g.z()) < lim))
    throw InputError("local map: point (" + std::to_string(p.x()) + ", " + std::to_string(p.y()) + ", " +
                     std::to_string(p.z()) +
                     ") is too far from the world origin for the voxel grid (more than 2^20 voxels); "
                     "check the poses or use a larger local_map.voxel_size_m");
  return {static_cast<std::int32_t>(std::floor(g.x())), static_cast<std::int32_t>(std::floor(g.y())),
          static_cast<std::int32_t>(std::floor(g.z()))};
}

Eigen::Vector3f LocalMap::center_of(const VoxelKey& k) const {
  const float v = static_cast<float>(config_.voxel_size_m);
  return {(static_cast<float>(k.x) + 0.5f) * v, (static_cast<float>(k.y) + 0.5f) * v,
          (static_cast<float>(k.z) + 0.5f) * v};
}

void LocalMap::insert(const std::vector<Eigen::Vector3f>& points, const std::vector<std::uint32_t>* labels,
                      std::uint32_t frame, std::vector<VoxelId>& newly_active) {
  if (labels && labels->size() != points.size())
    throw InputError("local map: " + std::to_string(labels->size()) + " labels for " +
                     std::to_string(points.size()) + " points");
  const std::uint32_t min_pts = static_cast<std::uint32_t>(config_.min_points_per_voxel);
  VoxelId last = kNoVoxel;
  VoxelKey last_key;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const VoxelKey k = key_of(points[i]);
    // Consecutive returns of a scan often fall into the same voxel.
    if (!(last != kNoVoxel && k == last_key)) {
      const VoxelId next = free_.empty() ? static_cast<VoxelId>(voxels_.size()) : free_.back();
      bool inserted = false;
      last = index_.find_or_insert(k.x, k.y, k.z, next, inserted);
      last_key = k;
      if (inserted) {
        if (!free_.empty()) {
          free_.pop_back();
          voxels_[last] = Voxel{};
        } else {
          voxels_.emplace_back();
        }
        voxels_[last].key = k;
        voxels_[last].alive = true;
      }
    }
    const VoxelId vid = last;
    Voxel& v = voxels_[vid];
    ++v.num_points;
    v.mean += (points[i] - v.mean) / static_cast<float>(v.num_points);
    if (labels) {
      const std::uint32_t l = (*labels)[i];
      if (v.label_votes == 0) {
        v.label = l;
        v.label_votes = 1;
      } else if (v.label == l) {
        ++v.label_votes;
      } else {
        --v.label_votes;
      }
    }
    if (!v.active && v.num_points >= min_pts) {
      v.active = true;
      v.activation_frame = frame;
      ++num_active_;
      newly_active.push_back(vid);
    }
  }
}

void LocalMap::remove(VoxelId id) {
  Voxel& v = voxels_[id];
  if (!v.alive) return;
  index_.erase(v.key.x, v.key.y, v.key.z);
  if (v.active) --num_active_;
  v.alive = false;
  v.active = false;
  free_.push_back(id);
}

void LocalMap::clear() {
  voxels_.clear();
  free_.clear();
  index_.clear();
  num_active_ = 0;
}

}  // namespace segmap::mapping
