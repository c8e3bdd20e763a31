#pragma once
// Training-time augmentation of a segment's points (before voxelization), seeded.

#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Core>

#include "segmap/trainer/config.hpp"

namespace segmap::trainer {

/// A well-mixed 64-bit value of a few integers (splitmix64 chain): per-sample seeds that do not
/// depend on thread scheduling.
std::uint64_t mix_seed(std::uint64_t a, std::uint64_t b = 0, std::uint64_t c = 0, std::uint64_t d = 0);

/// Random removal of U[0, max_removed_fraction] of the points, removal of the points on one side
/// of a random vertical plane (a U[0, max_occluded_fraction] fraction, so never more than half),
/// random rotation about z around the centroid. At least one point is always kept.
std::vector<Eigen::Vector3f> augment_points(const std::vector<Eigen::Vector3f>& points,
                                            const AugmentationConfig& cfg, std::mt19937_64& rng);

/// Whether a sample is flipped (rotate_grid_180), with probability cfg.flip_probability, from a generator
/// seeded with `seed` (its own stream: the other augmentations do not change when flips are switched on).
bool draw_flip(const AugmentationConfig& cfg, std::uint64_t seed);

/// Rotates a voxel grid [grid_x, grid_y, grid_z] (row-major, z fastest) by 180 degrees about the
/// vertical axis through its centre: cell (i, j, k) moves to (grid_x-1-i, grid_y-1-j, k). The grid is
/// centred on the segment's centroid, so this is the segment rotated about its centroid.
void rotate_grid_180(float* cells, const description::PreprocessingConfig& pre);

}  // namespace segmap::trainer
