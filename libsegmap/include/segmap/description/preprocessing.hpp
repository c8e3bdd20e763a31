#pragma once
// The preprocessing that turns a segment's points into the CNN's input: alignment,
// the 180-degree flip rule, scaling and binary voxelization. The trainer's batch
// builder and the deployed describer (cnn_descriptor.hpp) both call `voxelize_segment`,
// so training and inference cannot drift apart (the original release used two
// different flip rules and lost accuracy).

#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace segmap::description {

struct PreprocessingConfig {
  int grid_x = 32;  ///< cells along the aligned major axis
  int grid_y = 32;
  int grid_z = 16;
  double min_voxel_m = 0.1;  ///< a voxel side is max(extent / cells, min_voxel_m)
  bool align = true;         ///< 2D PCA alignment of x-y (off only for experiments)

  std::size_t cells() const { return static_cast<std::size_t>(grid_x) * grid_y * grid_z; }

  template <class V>
  void visit(V& v) {
    v.field("grid_x", grid_x, "Voxel grid cells along x (the aligned major axis); a multiple of 4.", {4, 256});
    v.field("grid_y", grid_y, "Voxel grid cells along y; a multiple of 4.", {4, 256});
    v.field("grid_z", grid_z, "Voxel grid cells along z (up); a multiple of 4.", {4, 256});
    v.field("min_voxel_m", min_voxel_m, "Smallest voxel side [m]: side = max(extent / cells, this).", {1e-3, 10.0});
    v.field("align", align, "Rotate about z so that the major axis of the x-y points is x (PCA), "
                            "then flip so that the lower half along y holds more points.");
  }
};

/// Throws ConfigError when a grid side is not a positive multiple of 4 (the CNN pools twice).
void check_preprocessing(const PreprocessingConfig& cfg);

/// The rotation about z applied by the alignment, and the centroid it is applied about.
struct Alignment {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  double yaw = 0.0;  ///< aligned = Rz(yaw) * (p - centroid)
};

/// 2D PCA of the x-y coordinates: rotate so that the major axis is x, then by 180 degrees
/// if needed so that at least as many points have y < mid as y > mid, mid being the middle
/// of the y extent after rotation. On a tie the same rule is applied along x (more points
/// with x < middle of the x extent).
Alignment compute_alignment(const std::vector<Eigen::Vector3f>& points, bool align = true);

/// Points relative to the centroid, rotated by the alignment.
std::vector<Eigen::Vector3f> apply_alignment(const std::vector<Eigen::Vector3f>& points,
                                             const Alignment& a);
/// The inverse of apply_alignment: aligned points back to where the segment was.
std::vector<Eigen::Vector3f> undo_alignment(const std::vector<Eigen::Vector3f>& aligned, const Alignment& a);

/// Voxel side per axis for aligned points: max((max - min) / cells, min_voxel_m).
Eigen::Vector3f voxel_scales(const std::vector<Eigen::Vector3f>& aligned, const PreprocessingConfig& cfg);

/// Index of cell (ix, iy, iz) in the occupancy buffer: x slowest, z fastest, which is the
/// layout of a [1, grid_x, grid_y, grid_z] tensor (channel, depth, height, width).
inline std::size_t cell_index(const PreprocessingConfig& cfg, int ix, int iy, int iz) {
  return (static_cast<std::size_t>(ix) * cfg.grid_y + iy) * cfg.grid_z + iz;
}

/// Writes the binary occupancy (cfg.cells() floats, 0 or 1) of the aligned segment, centred on
/// its centroid (the origin of the aligned frame) and returns the three voxel sides [m].
/// Points falling outside the grid (possible when the centroid is off the box middle) are dropped.
Eigen::Vector3f voxelize_aligned(const std::vector<Eigen::Vector3f>& aligned, const PreprocessingConfig& cfg,
                                 float* occupancy);

/// The inverse of voxelize_aligned for a (decoded) occupancy grid: the centre of every cell whose
/// value exceeds `threshold`, in the aligned frame, for the voxel sides `scales`. A point
/// voxelized into cell i lies within half a voxel side of that cell's centre on every axis.
std::vector<Eigen::Vector3f> occupied_cell_centres(const float* occupancy, const Eigen::Vector3f& scales,
                                                   const PreprocessingConfig& cfg, float threshold = 0.5f);

/// The whole preprocessing of one segment: alignment, scales, occupancy. `occupancy` must hold
/// cfg.cells() floats. Returns the voxel sides, the network's extra input.
Eigen::Vector3f voxelize_segment(const std::vector<Eigen::Vector3f>& points, const PreprocessingConfig& cfg,
                                 float* occupancy);

/// Convenience owning form of voxelize_segment.
struct VoxelGrid {
  std::vector<float> occupancy;
  Eigen::Vector3f scales = Eigen::Vector3f::Zero();
};
VoxelGrid voxelize_segment(const std::vector<Eigen::Vector3f>& points, const PreprocessingConfig& cfg);

}  // namespace segmap::description
