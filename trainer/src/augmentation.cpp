#include "segmap/trainer/augmentation.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace segmap::trainer {

std::uint64_t mix_seed(std::uint64_t a, std::uint64_t b, std::uint64_t c, std::uint64_t d) {
  std::uint64_t h = 0x9E3779B97F4A7C15ull;
  for (std::uint64_t x : {a, b, c, d}) {
    h ^= x + 0x9E3779B97F4A7C15ull + (h << 6) + (h >> 2);
    h += 0x9E3779B97F4A7C15ull;
    h = (h ^ (h >> 30)) * 0xBF58476D1CE4E5B9ull;
    h = (h ^ (h >> 27)) * 0x94D049BB133111EBull;
    h ^= h >> 31;
  }
  return h;
}

namespace {
double uniform(std::mt19937_64& rng, double lo, double hi) {
  // Not std::uniform_real_distribution: its output is not specified across standard libraries.
  const double u = static_cast<double>(rng() >> 11) * (1.0 / 9007199254740992.0);
  return lo + (hi - lo) * u;
}
}  // namespace

std::vector<Eigen::Vector3f> augment_points(const std::vector<Eigen::Vector3f>& points,
                                            const AugmentationConfig& cfg, std::mt19937_64& rng) {
  std::vector<Eigen::Vector3f> pts = points;
  if (pts.size() < 2) return pts;

  // Random removal.
  const double removed = uniform(rng, 0.0, cfg.max_removed_fraction);
  {
    std::vector<Eigen::Vector3f> kept;
    kept.reserve(pts.size());
    for (const auto& p : pts)
      if (uniform(rng, 0.0, 1.0) >= removed) kept.push_back(p);
    if (!kept.empty()) pts.swap(kept);
  }

  // Occlusion: drop the points with the smallest projection on a random horizontal direction.
  const double occluded = uniform(rng, 0.0, cfg.max_occluded_fraction);
  const double dir = uniform(rng, -M_PI, M_PI);
  const std::size_t drop = std::min(static_cast<std::size_t>(occluded * static_cast<double>(pts.size())),
                                    pts.size() - 1);
  if (drop > 0) {
    const Eigen::Vector2f n(static_cast<float>(std::cos(dir)), static_cast<float>(std::sin(dir)));
    std::vector<std::size_t> order(pts.size());
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](std::size_t i, std::size_t j) {
      return pts[i].head<2>().dot(n) < pts[j].head<2>().dot(n);
    });
    std::vector<Eigen::Vector3f> kept;
    kept.reserve(pts.size() - drop);
    std::vector<char> gone(pts.size(), 0);
    for (std::size_t k = 0; k < drop; ++k) gone[order[k]] = 1;
    for (std::size_t i = 0; i < pts.size(); ++i)
      if (!gone[i]) kept.push_back(pts[i]);
    pts.swap(kept);
  }

  // Rotation about z around the centroid.
  const double yaw = uniform(rng, -M_PI, M_PI);
  if (cfg.rotate) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& p : pts) c += p.cast<double>();
    c /= static_cast<double>(pts.size());
    const double cs = std::cos(yaw), sn = std::sin(yaw);
    for (auto& p : pts) {
      const double dx = p.x() - c.x(), dy = p.y() - c.y();
      p.x() = static_cast<float>(c.x() + cs * dx - sn * dy);
      p.y() = static_cast<float>(c.y() + sn * dx + cs * dy);
    }
  }
  return pts;
}

bool draw_flip(const AugmentationConfig& cfg, std::uint64_t seed) {
  if (cfg.flip_probability <= 0) return false;
  std::mt19937_64 rng(seed);
  return uniform(rng, 0.0, 1.0) < cfg.flip_probability;
}

void rotate_grid_180(float* cells, const description::PreprocessingConfig& pre) {
  const std::size_t nx = static_cast<std::size_t>(pre.grid_x), ny = static_cast<std::size_t>(pre.grid_y),
                    nz = static_cast<std::size_t>(pre.grid_z);
  const std::size_t columns = nx * ny;  // column c = i * ny + j maps to columns - 1 - c
  for (std::size_t c = 0; c < columns / 2; ++c) {
    float* a = cells + c * nz;
    float* b = cells + (columns - 1 - c) * nz;
    for (std::size_t k = 0; k < nz; ++k) std::swap(a[k], b[k]);
  }
}

}  // namespace segmap::trainer
