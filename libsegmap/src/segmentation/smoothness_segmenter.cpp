#include "segmap/segmentation/smoothness_segmenter.hpp"

#include <cmath>

#include <Eigen/Eigenvalues>

#include "segmap/config/fields.hpp"

namespace segmap::segmentation {

SmoothnessSegmenter::SmoothnessSegmenter(const SmoothnessSegmenterConfig& config, double voxel_size_m)
    : IncrementalSegmenter((config::validate(config), config.growing_radius_m), voxel_size_m, false),
      config_(config),
      normal_offsets_(offsets_within(config.normal_radius_m, voxel_size_m)),
      max_curvature_(static_cast<float>(config.max_curvature)),
      cos_max_angle_(static_cast<float>(std::cos(config.max_angle_deg * M_PI / 180.0))) {}

void SmoothnessSegmenter::prepare(mapping::LocalMap& map, const std::vector<mapping::VoxelId>& newly_active) {
  for (mapping::VoxelId id : newly_active) {
    mapping::Voxel& v = map.voxel(id);
    // Accumulate in double relative to the voxel's own mean: world coordinates are large.
    const Eigen::Vector3d origin = v.mean.cast<double>();
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    Eigen::Matrix3d sum2 = Eigen::Matrix3d::Zero();
    int n = 1;  // the voxel itself, at the origin
    map.for_each_at_offsets(v.key, normal_offsets_, [&](mapping::VoxelId w) {
      if (!map.voxel(w).active) return;
      const Eigen::Vector3d p = map.voxel(w).mean.cast<double>() - origin;
      sum += p;
      sum2 += p * p.transpose();
      ++n;
    });
    if (n < config_.min_normal_neighbours) {
      v.curvature = 1.f;
      v.normal.setZero();
      continue;
    }
    const Eigen::Vector3d mean = sum / n;
    const Eigen::Matrix3d cov = sum2 / n - mean * mean.transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);  // ascending eigenvalues
    const Eigen::Vector3d ev = es.eigenvalues().cwiseMax(0.0);
    const double total = ev.sum();
    v.curvature = total > 0 ? static_cast<float>(ev(0) / total) : 1.f;
    v.normal = es.eigenvectors().col(0).cast<float>();
  }
}

}  // namespace segmap::segmentation
