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

/// Sensor effects (each off by default, see AugmentationConfig): ground remnant, holes, scan lines,
/// resampling and jitter, in this order, each drawn from its own generator derived from `seed`, so that
/// switching one on or off does not change the random numbers the others draw. build_batch applies them before
/// augment_points, which has a generator of its own. Returns the points unchanged when all are off; never returns an empty set
/// for a non-empty input (a step that would remove every point is skipped).
std::vector<Eigen::Vector3f> augment_sensor_effects(const std::vector<Eigen::Vector3f>& points,
                                                    const AugmentationConfig& cfg, std::uint64_t seed);

/// Whether any sensor effect is on.
bool has_sensor_effects(const AugmentationConfig& cfg);

/// Cross-field checks the ranges of AugmentationConfig::visit cannot express (min <= max); throws ConfigError.
void check_augmentation_config(const AugmentationConfig& cfg);

/// Side of the local map's voxels (LocalMapConfig::voxel_size_m's default): the dataset holds one point per
/// active voxel, at the mean of its returns.
inline constexpr double kMapVoxelM = 0.1;
/// Height of the virtual LiDAR of the scan-line augmentation above the segment's lowest point (KITTI's
/// documented sensor height).
inline constexpr double kScanlineSensorHeightM = 1.73;
/// Visibility: direction bins of this many map voxels at the segment's distance, and how much farther than
/// the nearest point of its bin a point may be and still be seen (the thickness of a surface of voxels).
inline constexpr double kVisibilityBinVoxels = 1.5;
inline constexpr double kVisibilityToleranceM = 0.2;
/// Ground remnants: points within this of the lowest point form the footprint; the patch reaches
/// U[kMinGroundRemnantM, kMaxGroundRemnantM] beyond it.
inline constexpr double kGroundFootprintBandM = 0.3;
inline constexpr double kMinGroundRemnantM = 0.3;
inline constexpr double kMaxGroundRemnantM = 1.5;

// The steps of augment_sensor_effects with their random parameters explicit.

/// Adds N(0, sigma_m^2) to every coordinate.
std::vector<Eigen::Vector3f> jitter_points(const std::vector<Eigen::Vector3f>& points, double sigma_m,
                                           std::mt19937_64& rng);

/// One point per occupied cell of the grid of side `voxel_m` with a corner at `origin` (cell index
/// floor((p - origin) / voxel_m)), at the centroid of the cell's points; cells in the order of their first point.
std::vector<Eigen::Vector3f> resample_points(const std::vector<Eigen::Vector3f>& points, double voxel_m,
                                             const Eigen::Vector3d& origin);

/// Rings of a virtual LiDAR at `sensor`: beam k has elevation phase_rad + k * spacing_rad.
struct ScanlinePattern {
  Eigen::Vector3d sensor = Eigen::Vector3d::Zero();
  double spacing_rad = 0.0;
  double phase_rad = 0.0;
};
/// The sensor U[min_scanline_range_m, max_scanline_range_m] from the centroid in x-y in a random direction and
/// kScanlineSensorHeightM above the lowest point; spacing U[min, max] degrees, phase U[0, spacing).
/// The points a sensor at `viewpoint` sees: each point's direction from it falls into a bin of
/// kVisibilityBinVoxels map voxels at the segment centroid's distance (azimuth x elevation); a point
/// stays when it is at most kVisibilityToleranceM farther than the nearest point of its bin. Never
/// empty for a non-empty input.
std::vector<Eigen::Vector3f> visible_from(const std::vector<Eigen::Vector3f>& points, const Eigen::Vector3d& viewpoint);
/// A viewpoint U[min_view_range_m, max_view_range_m] from the centroid in x-y in a random direction,
/// kScanlineSensorHeightM above the lowest point.
Eigen::Vector3d draw_viewpoint(const std::vector<Eigen::Vector3f>& points, const AugmentationConfig& cfg,
                               std::mt19937_64& rng);

ScanlinePattern draw_scanlines(const std::vector<Eigen::Vector3f>& points, const AugmentationConfig& cfg,
                               std::mt19937_64& rng);
/// The points whose map cell (floor(z / kMapVoxelM)) a beam's cone crosses at the point's horizontal distance d
/// to the sensor: the cone's height sensor z + d tan(elevation) is within kMapVoxelM / 2 of the cell's centre
/// height. All points when none is.
std::vector<Eigen::Vector3f> keep_scanlines(const std::vector<Eigen::Vector3f>& points, const ScanlinePattern& s);

/// A vertical cylinder, infinite in z.
struct Hole {
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  double radius_m = 0.0;
};
/// U{0, ..., max_holes} holes, each centred on the x-y of a random point, radius U[kMapVoxelM, max_hole_radius_m].
std::vector<Hole> draw_holes(const std::vector<Eigen::Vector3f>& points, const AugmentationConfig& cfg,
                             std::mt19937_64& rng);
/// The points strictly outside every hole; all points when that would be none.
std::vector<Eigen::Vector3f> cut_holes(const std::vector<Eigen::Vector3f>& points, const std::vector<Hole>& holes);

/// The points followed by a ground patch: for the horizontal direction u = (cos, sin) of direction_rad, every
/// cell of the kMapVoxelM lattice (cells floor(x / kMapVoxelM), as the local map's) that no footprint point
/// (z <= lowest z + kGroundFootprintBandM) occupies and that lies beyond the footprint along u by at most
/// extent_m (beyond the footprint cell centres within about one cell sideways) gets one point: its centre
/// +-kMapVoxelM/4 in x and y, z = lowest z +-kMapVoxelM/5.
std::vector<Eigen::Vector3f> add_ground_remnant(const std::vector<Eigen::Vector3f>& points, double direction_rad,
                                                double extent_m, std::mt19937_64& rng);

/// Rotates a voxel grid [grid_x, grid_y, grid_z] (row-major, z fastest) by 180 degrees about the
/// vertical axis through its centre: cell (i, j, k) moves to (grid_x-1-i, grid_y-1-j, k). The grid is
/// centred on the segment's centroid, so this is the segment rotated about its centroid.
void rotate_grid_180(float* cells, const description::PreprocessingConfig& pre);

}  // namespace segmap::trainer
