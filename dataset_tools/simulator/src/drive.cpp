// The ego drive: speed profile along the path and one pose per scan.

#include <algorithm>
#include <cmath>

#include "segmap/sim/drive.hpp"
#include "segmap/sim/random.hpp"

namespace segmap::sim {

Drive plan_drive(const World& world, const DriveConfig& cfg, const SensorConfig& sensor, std::uint64_t seed) {
  const auto route = plan_route(world.grid, cfg, hash_of(seed, 0x40b7e));
  const Path path = Path::through(world.grid, route, cfg.lane_offset_m, cfg.turn_radius_m);
  const double total = cfg.pattern == "waypoints" ? path.length() : std::min(path.length(), cfg.length_m);

  // Speed limit per grid step: a cruise speed per straight, slower in turns; then
  // forward/backward passes bound acceleration and braking.
  const double ds = 0.5;
  const std::size_t n = static_cast<std::size_t>(std::ceil(total / ds)) + 1;
  const double vmin = std::min(cfg.speed_min_mps, cfg.speed_max_mps), vmax = std::max(cfg.speed_min_mps, cfg.speed_max_mps);
  std::vector<double> v(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double s = std::min(total, static_cast<double>(i) * ds);
    const std::size_t piece = path.piece_at(s);
    v[i] = path.in_turn(s) ? std::min(cfg.turn_speed_mps, vmax)
                           : vmin + (vmax - vmin) * unit_from_hash(hash_of(seed, 0x5bed, piece));
  }
  v[0] = std::min(v[0], cfg.turn_speed_mps);
  const double a = cfg.accel_mps2;
  for (std::size_t i = 1; i < n; ++i) v[i] = std::min(v[i], std::sqrt(v[i - 1] * v[i - 1] + 2 * a * ds));
  for (std::size_t i = n - 1; i-- > 0;) v[i] = std::min(v[i], std::sqrt(v[i + 1] * v[i + 1] + 2 * a * ds));
  std::vector<double> t(n, 0.0);
  for (std::size_t i = 1; i < n; ++i) t[i] = t[i - 1] + 2 * ds / (v[i - 1] + v[i]);

  Drive d;
  const double dt = 1.0 / sensor.rate_hz;
  std::size_t i = 0;
  Eigen::Vector2d last = path.position(0);
  double travelled = 0;
  for (std::size_t k = 0;; ++k) {
    const double tk = static_cast<double>(k) * dt;
    if (tk > t.back()) break;
    while (i + 2 < n && t[i + 1] < tk) ++i;
    const double f = std::clamp((tk - t[i]) / std::max(1e-9, t[i + 1] - t[i]), 0.0, 1.0);
    const double s = std::min(total, (static_cast<double>(i) + f) * ds);
    const Eigen::Vector2d xy = path.position(s);
    travelled += (xy - last).norm();
    last = xy;
    Pose T = ground_pose(world.terrain, xy, path.heading(s));
    T.translate(Eigen::Vector3d(0, 0, sensor.height_m));
    d.times.push_back(tk);
    d.poses.push_back(T);
    d.distance.push_back(travelled);
    d.arc.push_back(s);
  }
  return d;
}

RevisitStats count_revisits(const Drive& d, std::size_t n, double radius, double min_dt) {
  RevisitStats r;
  n = std::min(n, d.poses.size());
  for (std::size_t k = 0; k < n; ++k) {
    bool same = false, opposite = false;
    for (std::size_t j = 0; j < k && d.times[k] - d.times[j] > min_dt; ++j) {
      if ((d.poses[k].translation() - d.poses[j].translation()).head<2>().norm() > radius) continue;
      const double c = d.poses[k].linear().col(0).head<2>().normalized().dot(d.poses[j].linear().col(0).head<2>().normalized());
      same |= c > std::cos(M_PI / 4);
      opposite |= c < -std::cos(M_PI / 4);
    }
    r.scans += same || opposite;
    r.same_direction += same;
    r.opposite += opposite;
  }
  return r;
}

}  // namespace segmap::sim
