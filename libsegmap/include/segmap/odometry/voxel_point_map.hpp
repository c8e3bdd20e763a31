#pragma once
// The LiDAR odometry's local map: a hash of voxels, each holding at most a fixed number of points
// (the first ones that fell into it), in the world frame. Nearest-neighbour queries search the
// voxels that a ball of the query's maximum distance touches. Voxels far from the vehicle are
// dropped, so its size stays bounded over a drive of any length.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "segmap/mapping/voxel_hash_index.hpp"

namespace segmap::odometry {

/// Integer voxel coordinate of `c` for voxels of side 1 / `inv_voxel`, clamped within the hash key's
/// +-2^20 (beyond it keys would wrap; such points are never near anything real).
inline std::int32_t voxel_coordinate(double c, double inv_voxel) {
  constexpr double kLim = (1 << 20) - 2;
  return static_cast<std::int32_t>(std::clamp(std::floor(c * inv_voxel), -kLim, kLim));
}

class VoxelPointMap {
 public:
  /// Throws ConfigError unless voxel_size_m > 0 and 1 <= max_points_per_voxel <= 255.
  VoxelPointMap(double voxel_size_m, int max_points_per_voxel);

  double voxel_size() const { return voxel_; }
  int max_points_per_voxel() const { return max_points_; }

  /// Adds world points; a point whose voxel is full is skipped.
  void add(const std::vector<Eigen::Vector3d>& points);
  /// Drops every voxel whose first point lies farther than `max_distance_m` from `origin`.
  void remove_far(const Eigen::Vector3d& origin, double max_distance_m);
  void clear();

  /// The nearest map point to `q` within `max_distance_m`: true and `nearest`, `distance2` set (and
  /// `slot`, the voxel that holds it, when not null), or false when there is none that close.
  bool nearest(const Eigen::Vector3d& q, double max_distance_m, Eigen::Vector3d& nearest, double& distance2,
               std::uint32_t* slot = nullptr) const;
  /// The surface normal of voxel `slot` (from nearest()): the smallest principal direction of the map
  /// points within one voxel of the voxel's mean, over its 27-neighbourhood, when they form a surface
  /// (thin and two-dimensional); false where they do not (an edge, a pole, one beam's line of returns).
  /// Kept up to date by add() for every voxel that received points.
  bool normal(std::uint32_t slot, Eigen::Vector3d& n) const {
    if (!has_normal_[slot]) return false;
    n = normals_[slot].cast<double>();
    return true;
  }
  /// The points of the voxel that holds `p` (empty when none): `count` points from `*points`.
  const Eigen::Vector3d* voxel_points(const Eigen::Vector3d& p, int& count) const;

  std::size_t num_voxels() const { return index_.size(); }
  std::size_t num_points() const { return num_points_; }
  /// Every point, voxel by voxel (tests, export).
  std::vector<Eigen::Vector3d> points() const;
  /// Bytes held by the map's tables (points, counts, hash slots).
  std::size_t memory_bytes() const;

 private:
  struct Key {
    std::int32_t x, y, z;
  };
  Key key_of(const Eigen::Vector3d& p) const;
  void update_normal(std::uint32_t slot);

  double voxel_, inv_voxel_;
  int max_points_;
  mapping::VoxelHashIndex index_;
  std::vector<Eigen::Vector3d> points_;  ///< max_points_ per slot
  std::vector<std::uint8_t> count_;      ///< per slot; 0 = free slot
  std::vector<Key> keys_;                ///< per slot
  std::vector<std::uint32_t> free_;      ///< recycled slots
  std::vector<Eigen::Vector3f> normals_;  ///< per slot
  std::vector<std::uint8_t> has_normal_;  ///< per slot
  std::size_t num_points_ = 0;
};

}  // namespace segmap::odometry
