#include "segmap/evaluation/reconstruction_quality.hpp"

#include <cmath>
#include <cstdint>
#include <unordered_map>

namespace segmap::evaluation {

namespace {
// Points hashed into cubes of side `radius`: a counterpart lies in one of the 27 around.
struct Grid {
  double r;
  std::unordered_map<std::uint64_t, std::vector<Eigen::Vector3f>> cells;
  static std::uint64_t key(std::int64_t x, std::int64_t y, std::int64_t z) {
    return (std::uint64_t(x & 0x1FFFFF) << 42) | (std::uint64_t(y & 0x1FFFFF) << 21) | std::uint64_t(z & 0x1FFFFF);
  }
  Eigen::Vector3i cell(const Eigen::Vector3f& p) const {
    return {int(std::floor(p.x() / r)), int(std::floor(p.y() / r)), int(std::floor(p.z() / r))};
  }
  Grid(const std::vector<Eigen::Vector3f>& pts, double radius) : r(radius) {
    for (const auto& p : pts) {
      const auto c = cell(p);
      cells[key(c.x(), c.y(), c.z())].push_back(p);
    }
  }
  bool has_within(const Eigen::Vector3f& p) const {
    const auto c = cell(p);
    const float r2 = float(r * r);
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = cells.find(key(c.x() + dx, c.y() + dy, c.z() + dz));
          if (it == cells.end()) continue;
          for (const auto& q : it->second)
            if ((q - p).squaredNorm() <= r2) return true;
        }
    return false;
  }
};
}  // namespace

double fraction_with_counterpart(const std::vector<Eigen::Vector3f>& a, const std::vector<Eigen::Vector3f>& b,
                                 double radius) {
  if (a.empty()) return 0.0;
  const Grid g(b, radius);
  std::size_t hit = 0;
  for (const auto& p : a) hit += g.has_within(p);
  return double(hit) / double(a.size());
}

double reconstruction_ratio(const std::vector<Eigen::Vector3f>& original,
                            const std::vector<Eigen::Vector3f>& reconstruction, double radius) {
  return 0.5 * (fraction_with_counterpart(original, reconstruction, radius) +
                fraction_with_counterpart(reconstruction, original, radius));
}

}  // namespace segmap::evaluation
