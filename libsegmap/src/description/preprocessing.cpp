#include "segmap/description/preprocessing.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include <Eigen/Eigenvalues>

#include "segmap/common/error.hpp"

namespace segmap::description {

void check_preprocessing(const PreprocessingConfig& cfg) {
  auto check = [](const char* name, int n) {
    if (n < 4 || n % 4 != 0)
      throw ConfigError(std::string("preprocessing.") + name + " = " + std::to_string(n) +
                        ": the grid side must be a positive multiple of 4 (the CNN pools twice)");
  };
  check("grid_x", cfg.grid_x);
  check("grid_y", cfg.grid_y);
  check("grid_z", cfg.grid_z);
  if (!(cfg.min_voxel_m > 0.0))
    throw ConfigError("preprocessing.min_voxel_m must be positive, got " + std::to_string(cfg.min_voxel_m));
}

namespace {

// Number of points below minus above the middle of the extent along one axis.
long long balance(const std::vector<Eigen::Vector2d>& xy, int axis) {
  double lo = xy[0][axis], hi = lo;
  for (const auto& p : xy) {
    lo = std::min(lo, p[axis]);
    hi = std::max(hi, p[axis]);
  }
  const double mid = 0.5 * (lo + hi);
  long long b = 0;
  for (const auto& p : xy) b += p[axis] < mid ? 1 : (p[axis] > mid ? -1 : 0);
  return b;
}

}  // namespace

Alignment compute_alignment(const std::vector<Eigen::Vector3f>& points, bool align) {
  Alignment a;
  if (points.empty()) return a;
  for (const auto& p : points) a.centroid += p.cast<double>();
  a.centroid /= static_cast<double>(points.size());
  if (!align) return a;

  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (const auto& p : points) {
    const Eigen::Vector2d d(p.x() - a.centroid.x(), p.y() - a.centroid.y());
    cov += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(cov);
  const Eigen::Vector2d major = es.eigenvectors().col(1);  // eigenvalues ascending
  // Rotating `major` onto +x: yaw = -atan2(major.y, major.x).
  a.yaw = -std::atan2(major.y(), major.x());

  const double c = std::cos(a.yaw), s = std::sin(a.yaw);
  std::vector<Eigen::Vector2d> xy;
  xy.reserve(points.size());
  for (const auto& p : points) {
    const double dx = p.x() - a.centroid.x(), dy = p.y() - a.centroid.y();
    xy.emplace_back(c * dx - s * dy, s * dx + c * dy);
  }
  // The flip rule: the lower half along y holds at least as many points (tie: along x).
  long long b = balance(xy, 1);
  if (b == 0) b = balance(xy, 0);
  if (b < 0) a.yaw += a.yaw > 0 ? -M_PI : M_PI;
  return a;
}

std::vector<Eigen::Vector3f> apply_alignment(const std::vector<Eigen::Vector3f>& points,
                                             const Alignment& a) {
  const double c = std::cos(a.yaw), s = std::sin(a.yaw);
  std::vector<Eigen::Vector3f> out;
  out.reserve(points.size());
  for (const auto& p : points) {
    const Eigen::Vector3d d = p.cast<double>() - a.centroid;
    out.emplace_back(static_cast<float>(c * d.x() - s * d.y()), static_cast<float>(s * d.x() + c * d.y()),
                     static_cast<float>(d.z()));
  }
  return out;
}

std::vector<Eigen::Vector3f> undo_alignment(const std::vector<Eigen::Vector3f>& aligned, const Alignment& a) {
  const double c = std::cos(a.yaw), s = std::sin(a.yaw);
  std::vector<Eigen::Vector3f> out;
  out.reserve(aligned.size());
  for (const auto& p : aligned) {  // Rz(-yaw) * p + centroid
    const double x = p.x(), y = p.y();
    out.emplace_back(static_cast<float>(c * x + s * y + a.centroid.x()), static_cast<float>(-s * x + c * y + a.centroid.y()),
                     static_cast<float>(p.z() + a.centroid.z()));
  }
  return out;
}

Eigen::Vector3f voxel_scales(const std::vector<Eigen::Vector3f>& aligned, const PreprocessingConfig& cfg) {
  const float min_side = static_cast<float>(cfg.min_voxel_m);
  if (aligned.empty()) return Eigen::Vector3f::Constant(min_side);
  Eigen::Vector3f lo = aligned[0], hi = aligned[0];
  for (const auto& p : aligned) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Eigen::Vector3f cells(static_cast<float>(cfg.grid_x), static_cast<float>(cfg.grid_y),
                              static_cast<float>(cfg.grid_z));
  return ((hi - lo).array() / cells.array()).max(min_side).matrix();
}

Eigen::Vector3f voxelize_aligned(const std::vector<Eigen::Vector3f>& aligned, const PreprocessingConfig& cfg,
                                 float* occupancy) {
  std::fill(occupancy, occupancy + cfg.cells(), 0.f);
  const Eigen::Vector3f scales = voxel_scales(aligned, cfg);
  const int n[3] = {cfg.grid_x, cfg.grid_y, cfg.grid_z};
  for (const auto& p : aligned) {
    int idx[3];
    bool inside = true;
    for (int k = 0; k < 3; ++k) {
      idx[k] = static_cast<int>(std::floor(p[k] / scales[k] + 0.5f * static_cast<float>(n[k])));
      // The far boundary belongs to the last cell (a point exactly at max when centred).
      if (idx[k] == n[k] && p[k] / scales[k] <= 0.5f * static_cast<float>(n[k]) + 1e-4f) idx[k] = n[k] - 1;
      inside = inside && idx[k] >= 0 && idx[k] < n[k];
    }
    if (inside) occupancy[cell_index(cfg, idx[0], idx[1], idx[2])] = 1.f;
  }
  return scales;
}

std::vector<Eigen::Vector3f> occupied_cell_centres(const float* occupancy, const Eigen::Vector3f& scales,
                                                   const PreprocessingConfig& cfg, float threshold) {
  std::vector<Eigen::Vector3f> pts;
  const Eigen::Vector3f half(0.5f * static_cast<float>(cfg.grid_x), 0.5f * static_cast<float>(cfg.grid_y),
                             0.5f * static_cast<float>(cfg.grid_z));
  for (int x = 0; x < cfg.grid_x; ++x)
    for (int y = 0; y < cfg.grid_y; ++y)
      for (int z = 0; z < cfg.grid_z; ++z)
        if (occupancy[cell_index(cfg, x, y, z)] > threshold)
          pts.emplace_back((static_cast<float>(x) + 0.5f - half.x()) * scales.x(),
                           (static_cast<float>(y) + 0.5f - half.y()) * scales.y(),
                           (static_cast<float>(z) + 0.5f - half.z()) * scales.z());
  return pts;
}

Eigen::Vector3f voxelize_segment(const std::vector<Eigen::Vector3f>& points, const PreprocessingConfig& cfg,
                                 float* occupancy) {
  return voxelize_aligned(apply_alignment(points, compute_alignment(points, cfg.align)), cfg, occupancy);
}

VoxelGrid voxelize_segment(const std::vector<Eigen::Vector3f>& points, const PreprocessingConfig& cfg) {
  VoxelGrid g;
  g.occupancy.resize(cfg.cells());
  g.scales = voxelize_segment(points, cfg, g.occupancy.data());
  return g;
}

}  // namespace segmap::description
