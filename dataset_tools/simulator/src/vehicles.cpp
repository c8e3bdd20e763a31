// Cars (five body styles, scaled) and the curb-side parking along every street.

#include <algorithm>
#include <cmath>

#include "segmap/sim/random.hpp"
#include "segmap/sim/world.hpp"

namespace segmap::sim {

using Eigen::Vector2d;
using Eigen::Vector3d;

CarShape random_car_shape(Rng& rng) {
  CarShape s;
  switch (rng.integer(0, 4)) {
    case 0:  // sedan
      s = {4.6, 1.80, 0.72, 0.58, 2.5, -0.15, 0.18, 0.32, 0.35};
      break;
    case 1:  // hatchback
      s = {4.0, 1.75, 0.75, 0.62, 2.4, -0.45, 0.18, 0.30, 0.25};
      break;
    case 2:  // SUV
      s = {4.7, 1.90, 0.90, 0.75, 3.0, -0.40, 0.25, 0.38, 0.20};
      break;
    case 3:  // van
      s = {5.1, 2.00, 1.10, 0.95, 3.9, -0.45, 0.22, 0.36, 0.08};
      break;
    default:  // small city car
      s = {3.5, 1.62, 0.70, 0.65, 2.2, -0.20, 0.16, 0.28, 0.25};
      break;
  }
  const double k = rng.uniform(0.94, 1.06);
  s.length *= k;
  s.width *= rng.uniform(0.97, 1.03);
  s.body_height *= rng.uniform(0.95, 1.05);
  s.cabin_height *= rng.uniform(0.93, 1.07);
  s.cabin_length *= k;
  return s;
}

void add_car(Mesh& mesh, const Eigen::Isometry3d& T, const CarShape& s, std::uint32_t obj,
             std::vector<ObjectInfo>& objects) {
  const double hl = s.length / 2, hw = s.width / 2;
  // Body: a slab with slightly sloped front and back (bonnet, boot).
  Eigen::Isometry3d B = T;
  B.translate(Vector3d(0, 0, s.clearance));
  mesh.add_frustum(B, {hl, hw}, {hl - 0.15, hw - 0.04}, s.body_height, 0.0, obj, objects);
  // Cabin: tapered (windscreen, rear window).
  Eigen::Isometry3d C = T;
  C.translate(Vector3d(s.cabin_shift, 0, s.clearance + s.body_height));
  const double cl = s.cabin_length / 2;
  mesh.add_frustum(C, {cl, hw - 0.06}, {cl * (1 - s.top_taper), hw - 0.18}, s.cabin_height, -0.05 * cl, obj, objects);
  // Wheels under the wheel arches.
  const double wx = hl - 0.85 * s.wheel_radius - 0.45;
  for (double sx : {-1.0, 1.0})
    for (double sy : {-1.0, 1.0}) {
      Eigen::Isometry3d W = T;
      W.translate(Vector3d(sx * wx, sy * (hw - 0.12), s.wheel_radius));
      mesh.add_wheel(W, s.wheel_radius, 0.22, 8, obj, objects);
    }
  // Side mirrors.
  for (double sy : {-1.0, 1.0}) {
    Eigen::Isometry3d M = T;
    M.translate(Vector3d(s.cabin_shift + cl - 0.1, sy * (hw + 0.08), s.clearance + s.body_height + 0.1));
    mesh.add_box(M, Vector3d(0.08, 0.08, 0.06), obj, objects);
  }
}

namespace {

/// Parking along one side of a street from `a` to `b` (the curb side of the lane), cars facing `u`.
void park_along(World& w, Rng& rng, const Vector2d& a, const Vector2d& b) {
  const double len = (b - a).norm();
  if (len < 10) return;
  const Vector2d u = (b - a) / len;
  const double heading = std::atan2(u.y(), u.x());
  // Mean gap so that the density is about parked_cars_per_100m.
  const double density = w.config.parked_cars_per_100m;
  if (density <= 0) return;
  const double mean_gap = std::max(0.5, 100.0 / density - 4.5);
  double s = rng.uniform(0.0, mean_gap);
  while (true) {
    ParkingSlot p;
    p.shape = random_car_shape(rng);
    const double gap = -mean_gap * std::log(1.0 - rng.uniform() * 0.999) + 0.6;
    const double start = s, end = s + p.shape.length;
    if (end > len) break;
    p.centre = a + (start + end) / 2 * u + rng.uniform(-0.12, 0.12) * Vector2d(-u.y(), u.x());
    p.heading = heading + rng.uniform(-0.04, 0.04);
    p.room = std::min(gap, 6.0);
    p.reflectivity = static_cast<float>(rng.chance(0.3) ? rng.uniform(0.5, 0.8) : rng.uniform(0.08, 0.45));
    w.parking.push_back(p);
    s = end + gap;
  }
}

}  // namespace

void add_parking(World& w, Rng& rng) {
  const double hw = w.config.road_width_m / 2;
  const double lane = hw - 1.15;  // parked cars' centre line from the street centre
  const double clear = hw + 8.0;  // keep out of the intersections
  for (int j = 0; j < w.grid.ny(); ++j)
    for (int i = 0; i + 1 < w.grid.nx(); ++i) {
      const double y = w.grid.ys[j], x0 = w.grid.xs[i] + clear, x1 = w.grid.xs[i + 1] - clear;
      park_along(w, rng, {x0, y - lane}, {x1, y - lane});  // eastbound side (right-hand traffic)
      park_along(w, rng, {x1, y + lane}, {x0, y + lane});  // westbound
    }
  for (int i = 0; i < w.grid.nx(); ++i)
    for (int j = 0; j + 1 < w.grid.ny(); ++j) {
      const double x = w.grid.xs[i], y0 = w.grid.ys[j] + clear, y1 = w.grid.ys[j + 1] - clear;
      park_along(w, rng, {x + lane, y0}, {x + lane, y1});  // northbound
      park_along(w, rng, {x - lane, y1}, {x - lane, y0});  // southbound
    }
}

}  // namespace segmap::sim
