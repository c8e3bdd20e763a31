#include "segmap/trainer/augmentation.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>
#include <unordered_map>

#include "segmap/config/fields.hpp"
#include "segmap/common/error.hpp"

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

// Box-Muller from `uniform` (std::normal_distribution is not specified across standard libraries either).
double normal(std::mt19937_64& rng) {
  const double u1 = 1.0 - uniform(rng, 0.0, 1.0);  // (0, 1]
  const double u2 = uniform(rng, 0.0, 1.0);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

using CellKey = std::array<std::int64_t, 3>;
struct CellKeyHash {
  std::size_t operator()(const CellKey& k) const {
    return static_cast<std::size_t>(mix_seed(static_cast<std::uint64_t>(k[0]), static_cast<std::uint64_t>(k[1]),
                                             static_cast<std::uint64_t>(k[2])));
  }
};

std::int64_t cell_of(double x, double side) { return static_cast<std::int64_t>(std::floor(x / side)); }

// A virtual sensor U[min_range, max_range] from the centroid in x-y in a random direction (range drawn
// first), kScanlineSensorHeightM above the lowest point.
Eigen::Vector3d draw_sensor(const std::vector<Eigen::Vector3f>& points, double min_range, double max_range,
                            std::mt19937_64& rng) {
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  double lowest = std::numeric_limits<double>::infinity();
  for (const auto& p : points) {
    c += p.head<2>().cast<double>();
    lowest = std::min(lowest, static_cast<double>(p.z()));
  }
  if (!points.empty()) c /= static_cast<double>(points.size());
  if (points.empty()) lowest = 0;
  const double range = uniform(rng, min_range, max_range);
  const double dir = uniform(rng, -M_PI, M_PI);
  return {c.x() + range * std::cos(dir), c.y() + range * std::sin(dir), lowest + kScanlineSensorHeightM};
}

// Seeds of the sensor effects' streams (mixed with the sample's seed).
constexpr std::uint64_t kVisibilityStream = 0x7151, kGroundStream = 0x6e0d, kHoleStream = 0x401e, kScanlineStream = 0x5ca1,
                        kResampleStream = 0x7e5a, kJitterStream = 0x717e;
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

bool has_sensor_effects(const AugmentationConfig& cfg) {
  return cfg.jitter_sigma_m > 0 || cfg.resample_probability > 0 || cfg.scanline_probability > 0 ||
         cfg.max_holes > 0 || cfg.ground_remnant_probability > 0 || cfg.visibility_probability > 0;
}

void check_augmentation_config(const AugmentationConfig& cfg) {
  AugmentationConfig copy = cfg;
  segmap::config::Validator v("augmentation.");  // messages name the keys as a config file has them
  copy.visit(v);
  v.check_relations(copy);
}

std::vector<Eigen::Vector3f> jitter_points(const std::vector<Eigen::Vector3f>& points, double sigma_m,
                                           std::mt19937_64& rng) {
  std::vector<Eigen::Vector3f> out = points;
  for (auto& p : out)
    for (int a = 0; a < 3; ++a) p[a] = static_cast<float>(p[a] + sigma_m * normal(rng));
  return out;
}

std::vector<Eigen::Vector3f> resample_points(const std::vector<Eigen::Vector3f>& points, double voxel_m,
                                             const Eigen::Vector3d& origin) {
  std::unordered_map<CellKey, std::size_t, CellKeyHash> index;
  std::vector<Eigen::Vector3d> sum;
  std::vector<std::size_t> count;
  for (const auto& p : points) {
    const Eigen::Vector3d q = p.cast<double>() - origin;
    const CellKey k{cell_of(q.x(), voxel_m), cell_of(q.y(), voxel_m), cell_of(q.z(), voxel_m)};
    const auto [it, fresh] = index.emplace(k, sum.size());
    if (fresh) {
      sum.push_back(Eigen::Vector3d::Zero());
      count.push_back(0);
    }
    sum[it->second] += p.cast<double>();
    ++count[it->second];
  }
  std::vector<Eigen::Vector3f> out(sum.size());
  for (std::size_t i = 0; i < sum.size(); ++i) out[i] = (sum[i] / static_cast<double>(count[i])).cast<float>();
  return out;
}

std::vector<Eigen::Vector3f> visible_from(const std::vector<Eigen::Vector3f>& points, const Eigen::Vector3d& viewpoint) {
  if (points.empty()) return points;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : points) c += p.cast<double>();
  c /= static_cast<double>(points.size());
  const double bin = kVisibilityBinVoxels * kMapVoxelM / std::max(1.0, (c - viewpoint).norm());  // [rad]
  struct Ray {
    std::int64_t azimuth, elevation;
    double range;
  };
  std::vector<Ray> rays(points.size());
  std::unordered_map<CellKey, double, CellKeyHash> nearest;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d v = points[i].cast<double>() - viewpoint;
    const double range = v.norm();
    rays[i] = {cell_of(std::atan2(v.y(), v.x()), bin), cell_of(std::atan2(v.z(), v.head<2>().norm()), bin), range};
    auto [it, fresh] = nearest.try_emplace(CellKey{rays[i].azimuth, rays[i].elevation, 0}, range);
    if (!fresh) it->second = std::min(it->second, range);
  }
  std::vector<Eigen::Vector3f> kept;
  kept.reserve(points.size());
  for (std::size_t i = 0; i < points.size(); ++i)
    if (rays[i].range <= nearest.at(CellKey{rays[i].azimuth, rays[i].elevation, 0}) + kVisibilityToleranceM)
      kept.push_back(points[i]);
  return kept;
}

Eigen::Vector3d draw_viewpoint(const std::vector<Eigen::Vector3f>& points, const AugmentationConfig& cfg,
                               std::mt19937_64& rng) {
  return draw_sensor(points, cfg.min_view_range_m, cfg.max_view_range_m, rng);
}

ScanlinePattern draw_scanlines(const std::vector<Eigen::Vector3f>& points, const AugmentationConfig& cfg,
                               std::mt19937_64& rng) {
  ScanlinePattern s;
  s.sensor = draw_sensor(points, cfg.min_scanline_range_m, cfg.max_scanline_range_m, rng);
  s.spacing_rad = uniform(rng, cfg.min_scanline_spacing_deg, cfg.max_scanline_spacing_deg) * M_PI / 180.0;
  s.phase_rad = uniform(rng, 0.0, s.spacing_rad);
  return s;
}

std::vector<Eigen::Vector3f> keep_scanlines(const std::vector<Eigen::Vector3f>& points, const ScanlinePattern& s) {
  std::vector<Eigen::Vector3f> kept;
  kept.reserve(points.size());
  for (const auto& p : points) {
    // The height of the point's map cell: a beam marks the voxels it crosses.
    const double d = std::hypot(p.x() - s.sensor.x(), p.y() - s.sensor.y());
    const double dz = (static_cast<double>(cell_of(p.z(), kMapVoxelM)) + 0.5) * kMapVoxelM - s.sensor.z();
    // The cone nearest in height is that of floor or ceil of the continuous beam index (tan is monotonic).
    const double k0 = std::round((std::atan2(dz, d) - s.phase_rad) / s.spacing_rad);
    bool on = false;
    for (double k = k0 - 1; k <= k0 + 1 && !on; ++k) {
      const double elevation = s.phase_rad + k * s.spacing_rad;
      if (std::abs(elevation) >= 0.5 * M_PI) continue;
      on = std::abs(dz - d * std::tan(elevation)) <= 0.5 * kMapVoxelM;
    }
    if (on) kept.push_back(p);
  }
  return kept.empty() ? points : kept;
}

std::vector<Hole> draw_holes(const std::vector<Eigen::Vector3f>& points, const AugmentationConfig& cfg,
                             std::mt19937_64& rng) {
  std::vector<Hole> holes;
  if (points.empty() || cfg.max_holes <= 0) return holes;
  const int n = std::min(cfg.max_holes, static_cast<int>(uniform(rng, 0.0, cfg.max_holes + 1.0)));
  for (int i = 0; i < n; ++i) {
    const auto at = std::min(points.size() - 1,
                             static_cast<std::size_t>(uniform(rng, 0.0, static_cast<double>(points.size()))));
    Hole h;
    h.centre = points[at].head<2>().cast<double>();
    h.radius_m = uniform(rng, kMapVoxelM, std::max(kMapVoxelM, cfg.max_hole_radius_m));
    holes.push_back(h);
  }
  return holes;
}

std::vector<Eigen::Vector3f> cut_holes(const std::vector<Eigen::Vector3f>& points, const std::vector<Hole>& holes) {
  if (holes.empty()) return points;
  std::vector<Eigen::Vector3f> kept;
  kept.reserve(points.size());
  for (const auto& p : points) {
    bool inside = false;
    for (const auto& h : holes)
      if ((p.head<2>().cast<double>() - h.centre).squaredNorm() < h.radius_m * h.radius_m) {
        inside = true;
        break;
      }
    if (!inside) kept.push_back(p);
  }
  return kept.empty() ? points : kept;
}

std::vector<Eigen::Vector3f> add_ground_remnant(const std::vector<Eigen::Vector3f>& points, double direction_rad,
                                                double extent_m, std::mt19937_64& rng) {
  std::vector<Eigen::Vector3f> out = points;
  if (points.empty()) return out;
  const double v = kMapVoxelM, bin = 0.5 * v;
  double lowest = std::numeric_limits<double>::infinity();
  for (const auto& p : points) lowest = std::min(lowest, static_cast<double>(p.z()));
  const Eigen::Vector2d u(std::cos(direction_rad), std::sin(direction_rad)), w(-u.y(), u.x());

  // Per sideways bin of the footprint cells' centres, the farthest centre along u. A footprint cell is never
  // beyond the farthest of its own bin, so the patch never lands on the footprint.
  std::unordered_map<std::int64_t, double> farthest;
  std::int64_t x0 = std::numeric_limits<std::int64_t>::max(), y0 = x0, x1 = std::numeric_limits<std::int64_t>::min(),
               y1 = x1;
  for (const auto& p : points) {
    if (p.z() > lowest + kGroundFootprintBandM) continue;
    const std::int64_t ix = cell_of(p.x(), v), iy = cell_of(p.y(), v);
    const Eigen::Vector2d c((static_cast<double>(ix) + 0.5) * v, (static_cast<double>(iy) + 0.5) * v);
    const auto it = farthest.emplace(cell_of(c.dot(w), bin), c.dot(u)).first;
    it->second = std::max(it->second, c.dot(u));
    x0 = std::min(x0, ix), x1 = std::max(x1, ix), y0 = std::min(y0, iy), y1 = std::max(y1, iy);
  }
  const auto margin = static_cast<std::int64_t>(std::ceil(extent_m / v)) + 1;
  for (std::int64_t ix = x0 - margin; ix <= x1 + margin; ++ix)
    for (std::int64_t iy = y0 - margin; iy <= y1 + margin; ++iy) {
      const Eigen::Vector2d c((static_cast<double>(ix) + 0.5) * v, (static_cast<double>(iy) + 0.5) * v);
      const auto j = cell_of(c.dot(w), bin);
      double edge = -std::numeric_limits<double>::infinity();
      for (std::int64_t b = j - 1; b <= j + 1; ++b) {
        const auto it = farthest.find(b);
        if (it != farthest.end()) edge = std::max(edge, it->second);
      }
      const double s = c.dot(u);
      if (!(s > edge && s <= edge + extent_m)) continue;
      const double jx = uniform(rng, -0.25 * v, 0.25 * v), jy = uniform(rng, -0.25 * v, 0.25 * v),
                   jz = uniform(rng, -0.2 * v, 0.2 * v);
      out.emplace_back(static_cast<float>(c.x() + jx), static_cast<float>(c.y() + jy),
                       static_cast<float>(lowest + jz));
    }
  return out;
}

std::vector<Eigen::Vector3f> augment_sensor_effects(const std::vector<Eigen::Vector3f>& points,
                                                    const AugmentationConfig& cfg, std::uint64_t seed) {
  std::vector<Eigen::Vector3f> pts = points;
  if (pts.empty()) return pts;
  if (cfg.visibility_probability > 0) {
    std::mt19937_64 rng(mix_seed(seed, kVisibilityStream));
    if (uniform(rng, 0.0, 1.0) < cfg.visibility_probability) pts = visible_from(pts, draw_viewpoint(pts, cfg, rng));
  }
  if (cfg.ground_remnant_probability > 0) {
    std::mt19937_64 rng(mix_seed(seed, kGroundStream));
    if (uniform(rng, 0.0, 1.0) < cfg.ground_remnant_probability) {
      const double dir = uniform(rng, -M_PI, M_PI);
      const double extent = uniform(rng, kMinGroundRemnantM, kMaxGroundRemnantM);
      pts = add_ground_remnant(pts, dir, extent, rng);
    }
  }
  if (cfg.max_holes > 0) {
    std::mt19937_64 rng(mix_seed(seed, kHoleStream));
    pts = cut_holes(pts, draw_holes(pts, cfg, rng));
  }
  if (cfg.scanline_probability > 0) {
    std::mt19937_64 rng(mix_seed(seed, kScanlineStream));
    if (uniform(rng, 0.0, 1.0) < cfg.scanline_probability) pts = keep_scanlines(pts, draw_scanlines(pts, cfg, rng));
  }
  if (cfg.resample_probability > 0) {
    std::mt19937_64 rng(mix_seed(seed, kResampleStream));
    if (uniform(rng, 0.0, 1.0) < cfg.resample_probability) {
      const double side = uniform(rng, kMapVoxelM, std::max(kMapVoxelM, cfg.max_resample_voxel_m));
      const Eigen::Vector3d origin(uniform(rng, 0.0, side), uniform(rng, 0.0, side), uniform(rng, 0.0, side));
      pts = resample_points(pts, side, origin);
    }
  }
  if (cfg.jitter_sigma_m > 0) {
    std::mt19937_64 rng(mix_seed(seed, kJitterStream));
    pts = jitter_points(pts, cfg.jitter_sigma_m, rng);
  }
  return pts;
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
