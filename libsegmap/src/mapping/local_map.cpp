#include "segmap/mapping/local_map.hpp"

#include <cmath>
#include <string>

#include "segmap/common/error.hpp"
#include "segmap/config/fields.hpp"

namespace segmap::mapping {

namespace {
// Start sizes that a KITTI local map (50 m, 0.1 m voxels: 100-300 k voxels in 30-60 k
// blocks) fills without rehashing or reallocating on its first scans; larger maps grow.
constexpr std::size_t kInitialBlockSlots = 1u << 17;
constexpr std::size_t kInitialVoxels = 1u << 18;
constexpr std::size_t kInitialBlocks = 1u << 15;
}  // namespace

LocalMap::LocalMap(const LocalMapConfig& config)
    : config_((config::validate(config), config)), block_index_(kInitialBlockSlots) {
  inv_voxel_ = static_cast<float>(1.0 / config_.voxel_size_m);
  voxels_.reserve(kInitialVoxels);
  blocks_.reserve(kInitialBlocks);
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
  std::uint32_t block = VoxelHashIndex::kMissing;
  VoxelKey block_key;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const VoxelKey k = key_of(points[i]);
    // Consecutive returns of a scan mostly fall into the same block.
    const VoxelKey bk{k.x >> kBlockBits, k.y >> kBlockBits, k.z >> kBlockBits};
    if (block == VoxelHashIndex::kMissing || !(bk == block_key)) {
      const std::uint32_t next =
          free_blocks_.empty() ? static_cast<std::uint32_t>(blocks_.size()) : free_blocks_.back();
      bool inserted = false;
      block = block_index_.find_or_insert(bk.x, bk.y, bk.z, next, inserted);
      block_key = bk;
      if (inserted) {
        if (!free_blocks_.empty())
          free_blocks_.pop_back();
        else
          blocks_.emplace_back();
        blocks_[block].ids.fill(kNoVoxel);
        blocks_[block].count = 0;
      }
    }
    VoxelId& slot = blocks_[block].ids[local_index(k)];
    if (slot == kNoVoxel) {
      VoxelId id;
      if (!free_.empty()) {
        id = free_.back();
        free_.pop_back();
        voxels_[id] = Voxel{};
      } else {
        id = static_cast<VoxelId>(voxels_.size());
        voxels_.emplace_back();
      }
      voxels_[id].key = k;
      voxels_[id].alive = true;
      slot = id;
      ++blocks_[block].count;
    }
    const VoxelId vid = slot;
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
  const VoxelKey bk{v.key.x >> kBlockBits, v.key.y >> kBlockBits, v.key.z >> kBlockBits};
  const std::uint32_t b = block_index_.find(bk.x, bk.y, bk.z);
  blocks_[b].ids[local_index(v.key)] = kNoVoxel;
  if (--blocks_[b].count == 0) {
    block_index_.erase(bk.x, bk.y, bk.z);
    free_blocks_.push_back(b);
  }
  if (v.active) --num_active_;
  v.alive = false;
  v.active = false;
  free_.push_back(id);
}

void LocalMap::clear() {
  voxels_.clear();
  free_.clear();
  blocks_.clear();
  free_blocks_.clear();
  block_index_.clear();
  num_active_ = 0;
}

}  // namespace segmap::mapping
