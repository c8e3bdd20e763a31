#include "segmap/segmentation/ground_removal.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <Eigen/Eigenvalues>

#include "segmap/common/error.hpp"
#include "segmap/config/fields.hpp"
#include "segmap/io/semantic_classes.hpp"

namespace segmap::segmentation {

using CellGround = GroundDetector::CellGround;

GroundDetector::GroundDetector(const GroundRemovalConfig& config) : cfg_((config::validate(config), config)) {
  const double c = cfg_.cell_size_m;
  half_ = static_cast<int>(std::ceil(cfg_.max_range_m / c));
  const int side = 2 * half_;
  const std::size_t ncells = static_cast<std::size_t>(side) * static_cast<std::size_t>(side);
  // Cells in the order they are visited: outwards from the sensor.
  visit_.resize(ncells);
  std::iota(visit_.begin(), visit_.end(), 0u);
  std::vector<double> dist(ncells);
  for (std::size_t id = 0; id < ncells; ++id) {
    const double x = (static_cast<double>(id / static_cast<std::size_t>(side)) - half_ + 0.5) * c;
    const double y = (static_cast<double>(id % static_cast<std::size_t>(side)) - half_ + 0.5) * c;
    dist[id] = x * x + y * y;
  }
  std::stable_sort(visit_.begin(), visit_.end(), [&](std::uint32_t a, std::uint32_t b) { return dist[a] < dist[b]; });
}

const std::vector<std::uint8_t>& GroundDetector::detect(const PointCloud& scan) {
  const GroundRemovalConfig& cfg = cfg_;
  std::vector<std::uint8_t>& mask = mask_;
  mask.assign(scan.size(), 0);
  if (!cfg.enabled || scan.empty()) return mask;

  const double c = cfg.cell_size_m;
  const int half = half_;
  const int side = 2 * half;
  const std::size_t ncells = static_cast<std::size_t>(side) * static_cast<std::size_t>(side);
  auto cell_of = [&](float x, float y) -> long {
    const int i = static_cast<int>(std::floor(x / c)) + half;
    const int j = static_cast<int>(std::floor(y / c)) + half;
    if (i < 0 || j < 0 || i >= side || j >= side) return -1;
    return static_cast<long>(i) * side + j;
  };

  // Bucket the points by cell (counting sort), with each cell's lowest z.
  std::vector<long>& cell = cell_;
  cell.resize(scan.size());
  std::vector<std::uint32_t>& start = start_;
  start.assign(ncells + 1, 0);
  std::vector<float>& zmin = zmin_;
  zmin.assign(ncells, std::numeric_limits<float>::infinity());
  const float r2 = static_cast<float>(cfg.max_range_m * cfg.max_range_m);
  for (std::size_t k = 0; k < scan.size(); ++k) {
    const auto& p = scan[k];
    cell[k] = (p.x * p.x + p.y * p.y <= r2) ? cell_of(p.x, p.y) : -1;
    if (cell[k] < 0) continue;
    ++start[static_cast<std::size_t>(cell[k]) + 1];
    zmin[static_cast<std::size_t>(cell[k])] = std::min(zmin[static_cast<std::size_t>(cell[k])], p.z);
  }
  std::partial_sum(start.begin(), start.end(), start.begin());
  std::vector<std::uint32_t>& order = order_;
  order.resize(start.back());
  {
    std::vector<std::uint32_t>& fill = fill_;
    fill.assign(start.begin(), start.end() - 1);
    for (std::size_t k = 0; k < scan.size(); ++k)
      if (cell[k] >= 0) order[fill[static_cast<std::size_t>(cell[k])]++] = static_cast<std::uint32_t>(k);
  }

  const double max_grad = std::tan(cfg.max_slope_deg * M_PI / 180.0);
  const double cos_slope = std::cos(cfg.max_slope_deg * M_PI / 180.0);
  auto centre = [&](int i, int j) { return Eigen::Vector2d((i - half + 0.5) * c, (j - half + 0.5) * c); };

  // Candidate plane of every occupied cell.
  std::vector<CellGround>& cand = cand_;
  cand.assign(ncells, CellGround{});
  for (std::size_t id = 0; id < ncells; ++id) {
    const std::uint32_t b = start[id], e = start[id + 1];
    if (e == b) continue;
    const int i = static_cast<int>(id / static_cast<std::size_t>(side)), j = static_cast<int>(id % static_cast<std::size_t>(side));
    const Eigen::Vector2d cc = centre(i, j);
    const float top = zmin[id] + static_cast<float>(cfg.slab_thickness_m);
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    Eigen::Matrix3d sum2 = Eigen::Matrix3d::Zero();
    int n = 0;
    for (std::uint32_t k = b; k < e; ++k) {
      const auto& p = scan[order[k]];
      if (p.z > top) continue;
      const Eigen::Vector3d q(p.x - cc.x(), p.y - cc.y(), p.z);
      sum += q;
      sum2 += q * q.transpose();
      ++n;
    }
    const Eigen::Vector3d mean = sum / n;
    CellGround g;
    g.known = true;
    g.h = mean.z();  // level, at the slab's mean height, unless a plane fits
    if (n < cfg.min_plane_points) {
      cand[id] = g;
      continue;
    }
    const Eigen::Matrix3d cov = sum2 / n - mean * mean.transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
    Eigen::Vector3d nrm = es.eigenvectors().col(0);
    if (nrm.z() < 0) nrm = -nrm;
    // Too steep for ground, or a degenerate fit (a thin line of points): the level candidate
    // stays, still subject to the continuity test below.
    if (nrm.z() >= cos_slope) {
      g.gx = -nrm.x() / nrm.z();
      g.gy = -nrm.y() / nrm.z();
      g.h = mean.z() - g.gx * mean.x() - g.gy * mean.y();
    }
    cand[id] = g;
  }

  // Visit cells outwards from the sensor; each takes its neighbours' prediction.
  std::vector<CellGround>& ground = ground_;
  ground.assign(ncells, CellGround{});
  const double tol = cfg.max_step_m + max_grad * c;
  for (std::uint32_t id : visit_) {
    const int i = static_cast<int>(id / static_cast<std::uint32_t>(side)), j = static_cast<int>(id % static_cast<std::uint32_t>(side));
    const Eigen::Vector2d cc = centre(i, j);
    double pred = 0, wsum = 0, pgx = 0, pgy = 0;
    for (int di = -1; di <= 1; ++di)
      for (int dj = -1; dj <= 1; ++dj) {
        const int ni = i + di, nj = j + dj;
        if ((di == 0 && dj == 0) || ni < 0 || nj < 0 || ni >= side || nj >= side) continue;
        const CellGround& g = ground[static_cast<std::size_t>(ni) * static_cast<std::size_t>(side) + static_cast<std::size_t>(nj)];
        if (!g.known) continue;
        const Eigen::Vector2d d = cc - centre(ni, nj);
        pred += g.h + g.gx * d.x() + g.gy * d.y();
        pgx += g.gx;
        pgy += g.gy;
        wsum += 1;
      }
    CellGround p;
    if (wsum > 0) {
      p.h = pred / wsum;
      p.gx = pgx / wsum;
      p.gy = pgy / wsum;
    } else {
      p.h = -cfg.sensor_height_m;
    }
    p.known = true;
    const CellGround& cg = cand[id];
    if (cg.known && std::abs(cg.h - p.h) <= tol) {
      p = cg;
    }
    const double gn = std::hypot(p.gx, p.gy);
    if (gn > max_grad) {
      p.gx *= max_grad / gn;
      p.gy *= max_grad / gn;
    }
    ground[id] = p;

    const float band = static_cast<float>(cfg.height_above_ground_m);
    for (std::uint32_t k = start[id]; k < start[id + 1]; ++k) {
      const auto& q = scan[order[k]];
      const double zg = p.h + p.gx * (q.x - cc.x()) + p.gy * (q.y - cc.y());
      if (q.z <= zg + band) mask[order[k]] = 1;
    }
  }
  return mask;
}

std::vector<std::uint8_t> detect_ground(const PointCloud& scan, const GroundRemovalConfig& config) {
  GroundDetector d(config);
  return d.detect(scan);
}

GroundScore& GroundScore::operator+=(const GroundScore& o) {
  true_positive += o.true_positive;
  false_positive += o.false_positive;
  false_negative += o.false_negative;
  true_negative += o.true_negative;
  return *this;
}

GroundScore score_ground(const std::vector<std::uint8_t>& mask, const std::vector<PointLabel>& labels) {
  if (mask.size() != labels.size())
    throw InputError("ground score: " + std::to_string(labels.size()) + " labels for " +
                     std::to_string(mask.size()) + " points");
  GroundScore s;
  for (std::size_t k = 0; k < mask.size(); ++k) {
    const std::uint16_t id = labels[k].semantic;
    if (id == semantic_id::kUnlabeled || id == semantic_id::kOutlier) continue;
    const bool truth = is_ground(id);
    if (mask[k] && truth) ++s.true_positive;
    else if (mask[k]) ++s.false_positive;
    else if (truth) ++s.false_negative;
    else ++s.true_negative;
  }
  return s;
}

}  // namespace segmap::segmentation
