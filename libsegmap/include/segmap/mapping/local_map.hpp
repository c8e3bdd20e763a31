#pragma once
// The local map: a dynamic voxel grid in the world frame around the robot.
//
// Points are accumulated into voxels of side `voxel_size_m`, looked up in constant time
// through a hash of the 4x4x4 block that holds their integer grid key. A voxel becomes *active* once it holds `min_points_per_voxel`
// points; only active voxels are segmented. Each voxel keeps the running mean of its
// points (its representative point) and the streaming majority of the per-point labels
// fed with them, so that attributes such as SemanticKITTI labels travel with the
// voxel into segments. Voxel slots are recycled, so memory is bounded by the largest
// number of voxels alive at once, which the owner keeps bounded by removing what
// leaves the radius (see SegmentationPipeline).

#include <array>
#include <cstdint>
#include <limits>
#include <vector>

#include <Eigen/Core>

#include "segmap/mapping/voxel_hash_index.hpp"

namespace segmap::mapping {

struct LocalMapConfig {
  double voxel_size_m = 0.1;
  int min_points_per_voxel = 1;
  double radius_m = 50.0;

  template <class V>
  void visit(V& v) {
    v.field("voxel_size_m", voxel_size_m, "Side of a voxel of the local map [m].", {0.01, 10.0});
    v.field("min_points_per_voxel", min_points_per_voxel,
            "Points a voxel needs before it is active (segmented).", {1, 1000});
    v.field("radius_m", radius_m,
            "Radius of the cylinder (vertical axis) around the sensor that the local map keeps [m].",
            {1.0, 1000.0});
  }
};

/// Integer grid coordinates of a voxel.
struct VoxelKey {
  std::int32_t x = 0, y = 0, z = 0;
  bool operator==(const VoxelKey& o) const { return x == o.x && y == o.y && z == o.z; }
  VoxelKey operator+(const VoxelKey& o) const { return {x + o.x, y + o.y, z + o.z}; }
};

using VoxelId = std::uint32_t;
constexpr VoxelId kNoVoxel = VoxelHashIndex::kMissing;
/// Value of Voxel::segment for a voxel not in any segment.
constexpr std::uint32_t kNoSegment = 0;

struct Voxel {
  VoxelKey key;
  Eigen::Vector3f mean = Eigen::Vector3f::Zero();  ///< running mean of its points, world frame
  std::uint32_t num_points = 0;
  /// Streaming (Boyer-Moore) majority of the labels fed with its points: exact whenever one
  /// label holds more than half of the points.
  std::uint32_t label = 0;
  std::uint32_t label_votes = 0;
  /// Segment id owned by the segmenter (kNoSegment when none).
  std::uint32_t segment = kNoSegment;
  /// Surface normal and curvature, filled by segmenters that need them (smoothness).
  Eigen::Vector3f normal = Eigen::Vector3f::Zero();
  float curvature = 1.f;
  std::uint32_t activation_frame = 0;
  bool active = false;
  bool alive = false;
};

class LocalMap {
 public:
  explicit LocalMap(const LocalMapConfig& config = {});

  const LocalMapConfig& config() const { return config_; }

  /// Grid key of a world point. Throws InputError beyond +-2^20 voxels from the origin.
  VoxelKey key_of(const Eigen::Vector3f& p) const;
  /// Centre of a voxel in the world frame.
  Eigen::Vector3f center_of(const VoxelKey& k) const;

  /// Adds world points (with one label each, or `labels` null). Voxels that become active
  /// during this call are appended to `newly_active` (each once), stamped with `frame`.
  void insert(const std::vector<Eigen::Vector3f>& points, const std::vector<std::uint32_t>* labels,
              std::uint32_t frame, std::vector<VoxelId>& newly_active);

  /// The voxel at `k`, or kNoVoxel.
  VoxelId find(const VoxelKey& k) const {
    const std::uint32_t b = block_index_.find(k.x >> kBlockBits, k.y >> kBlockBits, k.z >> kBlockBits);
    return b == VoxelHashIndex::kMissing ? kNoVoxel : blocks_[b].ids[local_index(k)];
  }

  /// Calls f(id) for the voxel at every k + offset that exists. Looks each 4x4x4 block up
  /// once (offsets within +-4 voxels), which is what makes region growing fast.
  template <class F>
  void for_each_at_offsets(const VoxelKey& k, const std::vector<VoxelKey>& offsets, F&& f) const {
    constexpr std::uint32_t kUnfetched = 0xFFFFFFFEu;
    std::uint32_t cache[27];
    for (auto& c : cache) c = kUnfetched;
    const int bx0 = (k.x - 4) >> kBlockBits, by0 = (k.y - 4) >> kBlockBits, bz0 = (k.z - 4) >> kBlockBits;
    for (const VoxelKey& off : offsets) {
      const VoxelKey t = k + off;
      const int bx = t.x >> kBlockBits, by = t.y >> kBlockBits, bz = t.z >> kBlockBits;
      const unsigned cx = static_cast<unsigned>(bx - bx0), cy = static_cast<unsigned>(by - by0),
                     cz = static_cast<unsigned>(bz - bz0);
      std::uint32_t b;
      if (cx < 3 && cy < 3 && cz < 3) {
        std::uint32_t& c = cache[cx + 3 * cy + 9 * cz];
        if (c == kUnfetched) c = block_index_.find(bx, by, bz);
        b = c;
      } else {
        b = block_index_.find(bx, by, bz);
      }
      if (b == VoxelHashIndex::kMissing) continue;
      const VoxelId id = blocks_[b].ids[local_index(t)];
      if (id != kNoVoxel) f(id);
    }
  }
  const Voxel& voxel(VoxelId id) const { return voxels_[id]; }
  Voxel& voxel(VoxelId id) { return voxels_[id]; }

  void remove(VoxelId id);
  void clear();

  /// Calls f(id, voxel) for every voxel alive.
  template <class F>
  void for_each(F&& f) const {
    for (VoxelId i = 0; i < voxels_.size(); ++i)
      if (voxels_[i].alive) f(i, voxels_[i]);
  }

  std::size_t num_voxels() const { return voxels_.size() - free_.size(); }
  std::size_t num_active() const { return num_active_; }
  /// Voxel slots allocated (alive + recycled): the memory high-water mark.
  std::size_t capacity() const { return voxels_.size(); }

 private:
  // Voxel ids are stored in blocks of 4x4x4, found through a hash of the block key.
  static constexpr int kBlockBits = 2;
  struct Block {
    std::array<VoxelId, 64> ids;
    std::uint32_t count = 0;
  };
  static int local_index(const VoxelKey& k) { return (k.x & 3) | ((k.y & 3) << 2) | ((k.z & 3) << 4); }

  LocalMapConfig config_;
  float inv_voxel_;
  std::vector<Voxel> voxels_;
  std::vector<VoxelId> free_;
  std::vector<Block> blocks_;
  std::vector<std::uint32_t> free_blocks_;
  VoxelHashIndex block_index_;
  std::size_t num_active_ = 0;
};

}  // namespace segmap::mapping
