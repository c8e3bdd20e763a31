#pragma once
// Basic value types shared by every component.

#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace segmap {

/// One LiDAR return, laid out exactly like a record of a KITTI velodyne .bin file.
struct PointXYZI {
  float x = 0.f, y = 0.f, z = 0.f, intensity = 0.f;
  Eigen::Vector3f xyz() const { return {x, y, z}; }
};
static_assert(sizeof(PointXYZI) == 16, "PointXYZI must match the KITTI record size");

using PointCloud = std::vector<PointXYZI>;

/// Rigid transform. Poses map points from the named frame into the world: p_w = T_w_x * p_x.
using Pose = Eigen::Isometry3d;
using PoseList = std::vector<Pose, Eigen::aligned_allocator<Pose>>;

/// SemanticKITTI label of one point: semantic class in the low 16 bits, instance in the high 16.
struct PointLabel {
  std::uint16_t semantic = 0;
  std::uint16_t instance = 0;
  static PointLabel decode(std::uint32_t raw) {
    return {static_cast<std::uint16_t>(raw & 0xFFFFu), static_cast<std::uint16_t>(raw >> 16)};
  }
  std::uint32_t encode() const {
    return static_cast<std::uint32_t>(semantic) | (static_cast<std::uint32_t>(instance) << 16);
  }
};

}  // namespace segmap
