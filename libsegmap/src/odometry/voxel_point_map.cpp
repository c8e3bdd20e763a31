#include "segmap/odometry/voxel_point_map.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <Eigen/Eigenvalues>

#include "segmap/common/error.hpp"

namespace segmap::odometry {

VoxelPointMap::VoxelPointMap(double voxel_size_m, int max_points_per_voxel)
    : voxel_(voxel_size_m), inv_voxel_(1.0 / voxel_size_m), max_points_(max_points_per_voxel) {
  if (!(voxel_size_m > 0) || !std::isfinite(voxel_size_m))
    throw ConfigError("odometry voxel map: voxel size " + std::to_string(voxel_size_m) + " m must be positive");
  if (max_points_per_voxel < 1 || max_points_per_voxel > 255)
    throw ConfigError("odometry voxel map: " + std::to_string(max_points_per_voxel) +
                      " points per voxel is outside [1, 255]");
}

VoxelPointMap::Key VoxelPointMap::key_of(const Eigen::Vector3d& p) const {
  return {voxel_coordinate(p.x(), inv_voxel_), voxel_coordinate(p.y(), inv_voxel_), voxel_coordinate(p.z(), inv_voxel_)};
}

void VoxelPointMap::add(const std::vector<Eigen::Vector3d>& points) {
  const std::size_t m = static_cast<std::size_t>(max_points_);
  std::vector<std::uint32_t> dirty;
  for (const Eigen::Vector3d& p : points) {
    if (!p.allFinite()) continue;
    const Key k = key_of(p);
    std::uint32_t slot;
    if (!free_.empty()) {
      slot = free_.back();
    } else {
      slot = static_cast<std::uint32_t>(count_.size());
    }
    bool inserted = false;
    const std::uint32_t s = index_.find_or_insert(k.x, k.y, k.z, slot, inserted);
    if (inserted) {
      if (!free_.empty()) {
        free_.pop_back();
      } else {
        count_.push_back(0);
        keys_.push_back(k);
        points_.resize(points_.size() + m);
        normals_.emplace_back(Eigen::Vector3f::Zero());
        has_normal_.push_back(0);
      }
      keys_[s] = k;
      count_[s] = 0;
    }
    if (count_[s] >= max_points_) continue;
    points_[s * m + count_[s]] = p;
    if (count_[s] == 0 || has_normal_[s] != 2) dirty.push_back(s);
    has_normal_[s] = 2;  // marked: its normal is computed below
    ++count_[s];
    ++num_points_;
  }
  for (std::uint32_t s : dirty) update_normal(s);
}

void VoxelPointMap::update_normal(std::uint32_t slot) {
  const std::size_t m = static_cast<std::size_t>(max_points_);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int i = 0; i < count_[slot]; ++i) mean += points_[slot * m + static_cast<std::size_t>(i)];
  mean /= count_[slot];
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d sq = Eigen::Matrix3d::Zero();
  int n = 0;
  const double r2 = voxel_ * voxel_;
  const Key c = keys_[slot];
  for (std::int32_t x = c.x - 1; x <= c.x + 1; ++x)
    for (std::int32_t y = c.y - 1; y <= c.y + 1; ++y)
      for (std::int32_t z = c.z - 1; z <= c.z + 1; ++z) {
        const std::uint32_t s = index_.find(x, y, z);
        if (s == mapping::VoxelHashIndex::kMissing) continue;
        for (int i = 0; i < count_[s]; ++i) {
          const Eigen::Vector3d& p = points_[s * m + static_cast<std::size_t>(i)];
          if ((p - mean).squaredNorm() > r2) continue;
          const Eigen::Vector3d d = p - mean;
          sum += d;
          sq.noalias() += d * d.transpose();
          ++n;
        }
      }
  has_normal_[slot] = 0;
  if (n < 6) return;
  const Eigen::Vector3d mu = sum / n;
  const Eigen::Matrix3d C = sq / n - mu * mu.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
  es.computeDirect(C);
  const Eigen::Vector3d ev = es.eigenvalues();
  // A surface: thin (the smallest spread well below the middle one) and two-dimensional (not one
  // beam's line of returns, about which the smallest direction is arbitrary).
  if (!(ev(0) < 0.05 * ev(1) && ev(1) > 0.05 * ev(2))) return;
  normals_[slot] = es.eigenvectors().col(0).cast<float>();
  has_normal_[slot] = 1;
}

void VoxelPointMap::remove_far(const Eigen::Vector3d& origin, double max_distance_m) {
  const double d2 = max_distance_m * max_distance_m;
  const std::size_t m = static_cast<std::size_t>(max_points_);
  for (std::uint32_t s = 0; s < count_.size(); ++s) {
    if (count_[s] == 0) continue;
    if ((points_[s * m] - origin).squaredNorm() <= d2) continue;
    index_.erase(keys_[s].x, keys_[s].y, keys_[s].z);
    num_points_ -= count_[s];
    count_[s] = 0;
    free_.push_back(s);
  }
}

void VoxelPointMap::clear() {
  index_.clear();
  points_.clear();
  count_.clear();
  keys_.clear();
  free_.clear();
  normals_.clear();
  has_normal_.clear();
  num_points_ = 0;
}

bool VoxelPointMap::nearest(const Eigen::Vector3d& q, double max_distance_m, Eigen::Vector3d& nearest,
                            double& distance2, std::uint32_t* slot) const {
  double best = max_distance_m * max_distance_m;
  bool found = false;
  const std::size_t m = static_cast<std::size_t>(max_points_);
  const auto box_gap = [&](std::int32_t k, double c) {
    const double lo = k * voxel_;
    return std::max({lo - c, 0.0, c - (lo + voxel_)});
  };
  const auto visit = [&](std::int32_t x, std::int32_t y, std::int32_t z) {
    const double dx = box_gap(x, q.x()), dy = box_gap(y, q.y()), dz = box_gap(z, q.z());
    if (dx * dx + dy * dy + dz * dz > best) return;  // the voxel's box is farther than the best so far
    const std::uint32_t s = index_.find(x, y, z);
    if (s == mapping::VoxelHashIndex::kMissing) return;
    const Eigen::Vector3d* p = &points_[s * m];
    for (int i = 0; i < count_[s]; ++i) {
      const double d = (p[i] - q).squaredNorm();
      if (d <= best) {
        best = d;
        nearest = p[i];
        found = true;
        if (slot) *slot = s;
      }
    }
  };
  // The query's own voxel, then its 26 neighbours (where the nearest point almost always is, so that
  // the box test prunes the rest of the ball), then the rest of the ball.
  const Key c = key_of(q);
  const Key lo = key_of(q - Eigen::Vector3d::Constant(max_distance_m));
  const Key hi = key_of(q + Eigen::Vector3d::Constant(max_distance_m));
  visit(c.x, c.y, c.z);
  for (std::int32_t x = std::max(lo.x, c.x - 1); x <= std::min(hi.x, c.x + 1); ++x)
    for (std::int32_t y = std::max(lo.y, c.y - 1); y <= std::min(hi.y, c.y + 1); ++y)
      for (std::int32_t z = std::max(lo.z, c.z - 1); z <= std::min(hi.z, c.z + 1); ++z)
        if (x != c.x || y != c.y || z != c.z) visit(x, y, z);
  // Everything beyond the 3x3x3 block is at least `margin` from q: with a nearer point found, done.
  double margin = voxel_;
  for (int a = 0; a < 3; ++a) {
    const std::int32_t ca = a == 0 ? c.x : a == 1 ? c.y : c.z;
    margin = std::min({margin, q[a] - (ca - 1) * voxel_, (ca + 2) * voxel_ - q[a]});
  }
  if (found && best <= margin * margin) {
    distance2 = best;
    return true;
  }
  if (lo.x < c.x - 1 || lo.y < c.y - 1 || lo.z < c.z - 1 || hi.x > c.x + 1 || hi.y > c.y + 1 || hi.z > c.z + 1) {
    const auto inner = [](std::int32_t v, std::int32_t cv) { return v >= cv - 1 && v <= cv + 1; };
    for (std::int32_t x = lo.x; x <= hi.x; ++x)
      for (std::int32_t y = lo.y; y <= hi.y; ++y)
        for (std::int32_t z = lo.z; z <= hi.z; ++z)
          if (!(inner(x, c.x) && inner(y, c.y) && inner(z, c.z))) visit(x, y, z);
  }
  if (found) distance2 = best;
  return found;
}

const Eigen::Vector3d* VoxelPointMap::voxel_points(const Eigen::Vector3d& p, int& count) const {
  const Key k = key_of(p);
  const std::uint32_t s = index_.find(k.x, k.y, k.z);
  if (s == mapping::VoxelHashIndex::kMissing) {
    count = 0;
    return nullptr;
  }
  count = count_[s];
  return &points_[s * static_cast<std::size_t>(max_points_)];
}

std::vector<Eigen::Vector3d> VoxelPointMap::points() const {
  std::vector<Eigen::Vector3d> out;
  out.reserve(num_points_);
  const std::size_t m = static_cast<std::size_t>(max_points_);
  for (std::size_t s = 0; s < count_.size(); ++s)
    for (int i = 0; i < count_[s]; ++i) out.push_back(points_[s * m + static_cast<std::size_t>(i)]);
  return out;
}

std::size_t VoxelPointMap::memory_bytes() const {
  return points_.capacity() * sizeof(Eigen::Vector3d) + count_.capacity() + keys_.capacity() * sizeof(Key) +
         normals_.capacity() * sizeof(Eigen::Vector3f) + has_normal_.capacity() +
         free_.capacity() * sizeof(std::uint32_t) + index_.capacity() * 16;
}

}  // namespace segmap::odometry
