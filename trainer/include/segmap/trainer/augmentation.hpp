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

}  // namespace segmap::trainer
