// The ego drive: speed profile along the path and one pose per scan.

#include <algorithm>
#include <cmath>

#include "segmap/sim/drive.hpp"
#include "segmap/sim/random.hpp"

namespace segmap::sim {

Drive plan_drive(const World& world, const DriveConfig& cfg, const SensorConfig& sensor, std::uint64_t seed) {
  const auto route = plan_route(world.grid, cfg, hash_of(seed, 0x40b7e));
  const Path path = Path::through(world.grid, route, cfg.lane_offset_m, cfg.turn_radius_m, cfg.turn_transition_m);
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
  d.path = path;
  d.terrain = world.terrain;
  d.sensor_height_m = sensor.height_m;
  d.profile_end_m = total;
  d.profile_ds_m = ds;
  d.profile_t = std::move(t);
  d.profile_v = std::move(v);
  const double dt = 1.0 / sensor.rate_hz;
  Eigen::Vector2d last = path.position(0);
  double travelled = 0;
  for (std::size_t k = 0;; ++k) {
    const double tk = static_cast<double>(k) * dt;
    if (tk > d.profile_t.back()) break;
    const double s = d.arc_at(tk);
    const Eigen::Vector2d xy = path.position(s);
    travelled += (xy - last).norm();
    last = xy;
    d.times.push_back(tk);
    d.poses.push_back(d.pose_at(tk));
    d.distance.push_back(travelled);
    d.arc.push_back(s);
  }
  return d;
}

double Drive::arc_at(double t) const {
  const std::vector<double>& pt = profile_t;
  const std::size_t n = pt.size();
  if (n < 2) return 0;
  if (t < pt.front()) return profile_v.front() * (t - pt.front());
  if (t > pt.back()) return profile_end_m + profile_v.back() * (t - pt.back());
  // The profile step holding t (the last step for t at the end), linear in between.
  const std::size_t i =
      std::min<std::size_t>(static_cast<std::size_t>(std::lower_bound(pt.begin() + 1, pt.end(), t) - (pt.begin() + 1)), n - 2);
  const double f = std::clamp((t - pt[i]) / std::max(1e-9, pt[i + 1] - pt[i]), 0.0, 1.0);
  return std::min(profile_end_m, (static_cast<double>(i) + f) * profile_ds_m);
}

Pose Drive::pose_at(double t) const {
  const double s = arc_at(t);
  Eigen::Vector2d xy;
  double heading;
  if (s >= 0 && s <= path.length()) {
    xy = path.position(s);
    heading = path.heading(s);
  } else {
    const double end = s < 0 ? 0.0 : path.length();
    heading = path.heading(end);
    xy = path.position(end) + (s - end) * Eigen::Vector2d(std::cos(heading), std::sin(heading));
  }
  Pose T = ground_pose(terrain, xy, heading);
  T.translate(Eigen::Vector3d(0, 0, sensor_height_m));
  return T;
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
