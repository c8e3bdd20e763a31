// Things on and along the sidewalks: street trees, bushes, street lights, traffic
// signs near the intersections, fences and walls.

#include <algorithm>
#include <cmath>

#include "segmap/io/semantic_classes.hpp"
#include "segmap/sim/random.hpp"
#include "segmap/sim/world.hpp"

namespace segmap::sim {

using Eigen::Vector2d;
using Eigen::Vector3d;

namespace {

Eigen::Isometry3d at_ground(const World& w, const Vector2d& xy, double lift, double heading = 0) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.rotate(Eigen::AngleAxisd(heading, Vector3d::UnitZ()));
  T.translation() = Vector3d(xy.x(), xy.y(), w.terrain.height(xy.x(), xy.y()) + lift);
  return T;
}

void add_street_light(World& w, Rng& rng, const Vector2d& xy, const Vector2d& to_road, double lift) {
  const std::uint32_t obj = w.new_object(semantic_id::kPole, static_cast<float>(rng.uniform(0.5, 0.7)));
  const double h = rng.uniform(6.0, 8.5);
  w.mesh.add_prism(at_ground(w, xy, lift - 0.2), rng.uniform(0.08, 0.13), h + 0.2, 8, obj, w.objects);
  const double heading = std::atan2(to_road.y(), to_road.x());
  Eigen::Isometry3d T = at_ground(w, xy + 0.8 * to_road, lift + h - 0.1, heading);
  w.mesh.add_box(T, Vector3d(0.85, 0.06, 0.06), obj, w.objects);
  T.translation() += Vector3d(0.7 * to_road.x(), 0.7 * to_road.y(), -0.1);
  w.mesh.add_box(T, Vector3d(0.3, 0.15, 0.08), obj, w.objects);
}

void add_sign(World& w, Rng& rng, const Vector2d& xy, const Vector2d& to_road, double lift) {
  const std::uint32_t pole = w.new_object(semantic_id::kPole, 0.6f);
  const double h = rng.uniform(2.2, 2.9);
  w.mesh.add_prism(at_ground(w, xy, lift - 0.2), 0.04, h + 0.2, 6, pole, w.objects);
  const std::uint32_t plate = w.new_object(semantic_id::kTrafficSign, static_cast<float>(rng.uniform(0.8, 1.0)));
  // Facing the oncoming traffic: the plate's normal along the street.
  const double heading = std::atan2(to_road.y(), to_road.x());
  const double s = rng.uniform(0.3, 0.45);
  Eigen::Isometry3d T = at_ground(w, xy, lift + h + s * 0.9, heading);
  w.mesh.add_box(T, Vector3d(0.02, s, s), plate, w.objects);
}

/// One side of a block: the curb runs from `a` to `b`; `in` points into the sidewalk.
void sidewalk_side(World& w, Rng& rng, const Vector2d& a, const Vector2d& b, const Vector2d& in) {
  const auto& c = w.config;
  const double len = (b - a).norm();
  const Vector2d u = (b - a) / len;
  const double lift = c.curb_height_m;
  const double tree_off = std::min(1.0, c.sidewalk_width_m * 0.35);
  for (double s = rng.uniform(4.0, c.tree_spacing_m); s < len - 4.0; s += c.tree_spacing_m * rng.uniform(0.8, 1.2)) {
    if (!rng.chance(c.tree_prob)) continue;
    const Vector2d p = a + s * u + tree_off * in;
    add_tree(w, rng, p, rng.uniform(0.8, 1.2));
  }
  for (double s = c.pole_spacing_m * rng.uniform(0.3, 0.7); s < len - 2.0; s += c.pole_spacing_m * rng.uniform(0.9, 1.1))
    add_street_light(w, rng, a + s * u + 0.35 * in, -in, lift);
  // Signs next to the intersections at both ends.
  if (rng.chance(0.6)) add_sign(w, rng, a + rng.uniform(2.0, 6.0) * u + 0.3 * in, u, lift);
  if (rng.chance(0.6)) add_sign(w, rng, b - rng.uniform(2.0, 6.0) * u + 0.3 * in, -u, lift);
  // Now and then a bush or a low wall at the back of the sidewalk.
  if (rng.chance(0.2)) {
    const double s0 = rng.uniform(5.0, std::max(6.0, len - 15.0));
    add_fence(w, rng, a + s0 * u + (c.sidewalk_width_m - 0.2) * in, a + std::min(len - 2.0, s0 + rng.uniform(5.0, 15.0)) * u + (c.sidewalk_width_m - 0.2) * in);
  }
}

}  // namespace

void add_tree(World& w, Rng& rng, const Vector2d& xy, double scale) {
  const double lift = w.terrain.height(xy.x(), xy.y());
  const std::uint32_t trunk = w.new_object(semantic_id::kTrunk, static_cast<float>(rng.uniform(0.4, 0.6)));
  const double th = scale * rng.uniform(2.0, 3.8), tr = scale * rng.uniform(0.12, 0.28);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Vector3d(xy.x(), xy.y(), lift - 0.2);
  w.mesh.add_prism(T, tr, th + 0.8, 7, trunk, w.objects);
  const std::uint32_t canopy = w.new_object(semantic_id::kVegetation, static_cast<float>(rng.uniform(0.5, 0.8)));
  const Vector3d radii(scale * rng.uniform(1.6, 3.2), scale * rng.uniform(1.6, 3.2), scale * rng.uniform(1.3, 2.8));
  const Vector3d centre(xy.x() + rng.uniform(-0.3, 0.3), xy.y() + rng.uniform(-0.3, 0.3), lift + th + 0.7 * radii.z());
  w.mesh.add_blob(centre, radii, 0.3, 2, rng, canopy, w.objects);
  // A second lobe makes the canopy irregular.
  if (rng.chance(0.5)) {
    const Vector3d off(rng.uniform(-1, 1) * radii.x() * 0.5, rng.uniform(-1, 1) * radii.y() * 0.5, rng.uniform(0.0, 0.6) * radii.z());
    w.mesh.add_blob(centre + off, radii * rng.uniform(0.5, 0.75), 0.3, 1, rng, canopy, w.objects);
  }
}

void add_bush(World& w, Rng& rng, const Vector2d& xy, double r) {
  const std::uint32_t obj = w.new_object(semantic_id::kVegetation, static_cast<float>(rng.uniform(0.5, 0.8)));
  const double g = w.terrain.height(xy.x(), xy.y());
  w.mesh.add_blob(Vector3d(xy.x(), xy.y(), g + 0.6 * r), Vector3d(r * rng.uniform(0.8, 1.5), r * rng.uniform(0.8, 1.5), r * 0.8),
                  0.35, 1, rng, obj, w.objects);
}

void add_fence(World& w, Rng& rng, const Vector2d& a, const Vector2d& b) {
  const double len = (b - a).norm();
  if (len < 0.5) return;
  const Vector2d u = (b - a) / len;
  const double heading = std::atan2(u.y(), u.x());
  const bool wall = rng.chance(0.4);
  const std::uint32_t obj = w.new_object(semantic_id::kFence, static_cast<float>(rng.uniform(0.35, 0.6)));
  const double h = wall ? rng.uniform(0.8, 2.2) : rng.uniform(1.0, 1.8);
  const double thick = wall ? rng.uniform(0.2, 0.35) : 0.04;
  // Pieces of at most 5 m, so that the panels follow the slope.
  const int pieces = std::max(1, static_cast<int>(std::ceil(len / 5.0)));
  for (int k = 0; k < pieces; ++k) {
    const Vector2d m = a + (k + 0.5) * (len / pieces) * u;
    Eigen::Isometry3d T = at_ground(w, m, h / 2 - 0.15, heading);
    w.mesh.add_box(T, Vector3d(len / pieces / 2, thick / 2, h / 2 + 0.15), obj, w.objects);
  }
  if (!wall)
    for (double s = 0; s <= len + 1e-6; s += 2.5) {
      Eigen::Isometry3d T = at_ground(w, a + s * u, h / 2 - 0.1, heading);
      w.mesh.add_box(T, Vector3d(0.04, 0.04, h / 2 + 0.15), obj, w.objects);
    }
}

void add_street_objects(World& w, Rng& rng) {
  const double hw = w.config.road_width_m / 2;
  for (int i = 0; i + 1 < w.grid.nx(); ++i)
    for (int j = 0; j + 1 < w.grid.ny(); ++j) {
      const double x0 = w.grid.xs[i] + hw, x1 = w.grid.xs[i + 1] - hw;
      const double y0 = w.grid.ys[j] + hw, y1 = w.grid.ys[j + 1] - hw;
      sidewalk_side(w, rng, {x0, y0}, {x1, y0}, {0, 1});
      sidewalk_side(w, rng, {x1, y1}, {x0, y1}, {0, -1});
      sidewalk_side(w, rng, {x0, y1}, {x0, y0}, {1, 0});
      sidewalk_side(w, rng, {x1, y0}, {x1, y1}, {-1, 0});
    }
  // The outer sidewalks, beyond the outermost streets.
  const auto& xs = w.grid.xs;
  const auto& ys = w.grid.ys;
  for (std::size_t i = 0; i + 1 < xs.size(); ++i) {
    sidewalk_side(w, rng, {xs[i + 1] - hw, ys.front() - hw}, {xs[i] + hw, ys.front() - hw}, {0, -1});
    sidewalk_side(w, rng, {xs[i] + hw, ys.back() + hw}, {xs[i + 1] - hw, ys.back() + hw}, {0, 1});
  }
  for (std::size_t j = 0; j + 1 < ys.size(); ++j) {
    sidewalk_side(w, rng, {xs.front() - hw, ys[j] + hw}, {xs.front() - hw, ys[j + 1] - hw}, {-1, 0});
    sidewalk_side(w, rng, {xs.back() + hw, ys[j + 1] - hw}, {xs.back() + hw, ys[j] + hw}, {1, 0});
  }
}

}  // namespace segmap::sim
