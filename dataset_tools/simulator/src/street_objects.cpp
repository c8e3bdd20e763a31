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
    add_tree(w, rng, p, rng.uniform(0.9, 1.5));
  }
  for (double s = c.pole_spacing_m * rng.uniform(0.3, 0.7); s < len - 2.0; s += c.pole_spacing_m * rng.uniform(0.9, 1.1))
    add_street_light(w, rng, a + s * u + 0.35 * in, -in, lift);
  // Signs next to the intersections at both ends.
  if (rng.chance(0.6)) add_sign(w, rng, a + rng.uniform(2.0, 6.0) * u + 0.3 * in, u, lift);
  if (rng.chance(0.6)) add_sign(w, rng, b - rng.uniform(2.0, 6.0) * u + 0.3 * in, -u, lift);
  // Clutter along the sidewalk, near the curb or at its back.
  const double clutter_gap = 100.0 / std::max(1e-6, c.clutter_per_100m);
  if (c.clutter_per_100m > 0)
    for (double s = clutter_gap * rng.uniform(0.2, 1.0); s < len - 3.0; s += clutter_gap * rng.uniform(0.5, 1.5))
      add_clutter(w, rng, a + s * u + (rng.chance(0.5) ? 0.6 : c.sidewalk_width_m - 0.5) * in, u, lift);
  // Now and then a hedge, a fence or a low wall at the back of the sidewalk.
  if (rng.chance(0.5 * c.hedge_prob)) {
    const double s0 = rng.uniform(2.0, std::max(3.0, len - 20.0));
    add_hedge(w, rng, a + s0 * u + (c.sidewalk_width_m + 0.5) * in,
              a + std::min(len - 2.0, s0 + rng.uniform(8.0, 30.0)) * u + (c.sidewalk_width_m + 0.5) * in, rng.uniform(0.8, 2.0));
  } else if (rng.chance(0.2)) {
    const double s0 = rng.uniform(5.0, std::max(6.0, len - 15.0));
    add_fence(w, rng, a + s0 * u + (c.sidewalk_width_m - 0.2) * in, a + std::min(len - 2.0, s0 + rng.uniform(5.0, 15.0)) * u + (c.sidewalk_width_m - 0.2) * in);
  }
}

}  // namespace

float surface_transmission(double density, int crossings) {
  const double d = std::clamp(density, 0.0, 1.0);
  return static_cast<float>(std::pow(1.0 - d, 1.0 / std::max(1, crossings)));
}

void add_canopy(World& w, Rng& rng, const Vector3d& centre, const Vector3d& radii, double density, std::uint32_t obj) {
  w.objects[obj].transmission = surface_transmission(density, 4);
  w.mesh.add_blob(centre, radii, 0.25, 2, rng, obj, w.objects);
  w.mesh.add_blob(centre, radii * 0.55, 0.2, 1, rng, obj, w.objects);
}

namespace {

/// A straight branch (or trunk) from `from` to `to`, of radius r.
void add_limb(World& w, const Vector3d& from, const Vector3d& to, double r, int sides, std::uint32_t obj) {
  const Vector3d d = to - from;
  const double len = d.norm();
  if (len < 1e-3) return;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond::FromTwoVectors(Vector3d::UnitZ(), d / len).toRotationMatrix();
  T.translation() = from;
  w.mesh.add_prism(T, r, len, sides, obj, w.objects);
}

}  // namespace

void add_tree(World& w, Rng& rng, const Vector2d& xy, double scale) {
  const double g = w.terrain.height(xy.x(), xy.y());
  const double density = std::clamp(w.config.canopy_density + rng.uniform(-0.1, 0.1), 0.02, 0.99);
  const std::uint32_t trunk = w.new_object(semantic_id::kTrunk, static_cast<float>(rng.uniform(0.4, 0.6)));
  const std::uint32_t canopy = w.new_object(semantic_id::kVegetation, static_cast<float>(rng.uniform(0.5, 0.8)));
  const Vector3d base(xy.x(), xy.y(), g - 0.2);
  const double species = rng.uniform();
  if (species < 0.5) {
    // Round-crowned broadleaf (lime, maple): trunk, a few limbs into one or two lobes.
    const double th = scale * rng.uniform(2.0, 3.6), tr = scale * rng.uniform(0.12, 0.28);
    const Vector3d radii(scale * rng.uniform(1.8, 3.4), scale * rng.uniform(1.8, 3.4), scale * rng.uniform(1.5, 2.8));
    const Vector3d centre(xy.x() + rng.uniform(-0.4, 0.4), xy.y() + rng.uniform(-0.4, 0.4), g + th + 0.75 * radii.z());
    add_limb(w, base, Vector3d(xy.x(), xy.y(), g + th + 0.4 * radii.z()), tr, 7, trunk);
    const int limbs = rng.integer(2, 4);
    for (int k = 0; k < limbs; ++k) {
      const double a = rng.uniform(0, 2 * M_PI), reach = rng.uniform(0.5, 0.8);
      const Vector3d from(xy.x(), xy.y(), g + th * rng.uniform(0.8, 1.0));
      add_limb(w, from, centre + Vector3d(reach * radii.x() * std::cos(a), reach * radii.y() * std::sin(a), rng.uniform(-0.2, 0.3) * radii.z()),
               tr * 0.4, 5, trunk);
    }
    add_canopy(w, rng, centre, radii, density, canopy);
    if (rng.chance(0.5)) {
      const Vector3d off(rng.uniform(-1, 1) * radii.x() * 0.5, rng.uniform(-1, 1) * radii.y() * 0.5, rng.uniform(0.0, 0.6) * radii.z());
      w.mesh.add_blob(centre + off, radii * rng.uniform(0.5, 0.75), 0.3, 1, rng, canopy, w.objects);
    }
  } else if (species < 0.72) {
    // Conifer: a short bare trunk, then tiers of foliage narrowing to the top.
    const double th = scale * rng.uniform(0.5, 1.2), tr = scale * rng.uniform(0.12, 0.22);
    const double height = scale * rng.uniform(5.0, 9.0), r0 = scale * rng.uniform(1.4, 2.4);
    add_limb(w, base, Vector3d(xy.x(), xy.y(), g + th + 0.8 * height), tr, 7, trunk);
    const int tiers = 3;
    for (int k = 0; k < tiers; ++k) {
      const double f = static_cast<double>(k) / tiers;
      const double r = r0 * (1.0 - 0.6 * f), h = height / tiers * 0.75;
      add_canopy(w, rng, Vector3d(xy.x(), xy.y(), g + th + height * (0.15 + 0.8 * f)), Vector3d(r, r, h), density, canopy);
    }
  } else {
    // Spreading crown (plane, oak): a high crown of several lobes, wide over the sidewalk.
    const double th = scale * rng.uniform(2.8, 4.2), tr = scale * rng.uniform(0.18, 0.35);
    const Vector3d top(xy.x(), xy.y(), g + th);
    add_limb(w, base, top, tr, 8, trunk);
    const int lobes = rng.integer(3, 4);
    for (int k = 0; k < lobes; ++k) {
      const double a = 2 * M_PI * (k + rng.uniform(-0.3, 0.3)) / lobes, d = scale * rng.uniform(1.2, 2.6);
      const Vector3d radii(scale * rng.uniform(1.5, 2.5), scale * rng.uniform(1.5, 2.5), scale * rng.uniform(1.0, 1.8));
      const Vector3d c = top + Vector3d(d * std::cos(a), d * std::sin(a), radii.z() * rng.uniform(0.6, 1.2));
      add_limb(w, top, c, tr * 0.45, 5, trunk);
      add_canopy(w, rng, c, radii, density, canopy);
    }
  }
}

void add_bush(World& w, Rng& rng, const Vector2d& xy, double r) {
  const std::uint32_t obj = w.new_object(semantic_id::kVegetation, static_cast<float>(rng.uniform(0.5, 0.8)));
  w.objects[obj].transmission = surface_transmission(w.config.hedge_density, 2);
  const double g = w.terrain.height(xy.x(), xy.y());
  w.mesh.add_blob(Vector3d(xy.x(), xy.y(), g + 0.6 * r), Vector3d(r * rng.uniform(0.8, 1.5), r * rng.uniform(0.8, 1.5), r * 0.8),
                  0.35, 1, rng, obj, w.objects);
}

void add_hedge(World& w, Rng& rng, const Vector2d& a, const Vector2d& b, double height) {
  const double len = (b - a).norm();
  if (len < 0.5) return;
  const Vector2d u = (b - a) / len;
  const std::uint32_t obj = w.new_object(semantic_id::kVegetation, static_cast<float>(rng.uniform(0.45, 0.75)));
  w.objects[obj].transmission = surface_transmission(w.config.hedge_density, 2);
  const double thick = rng.uniform(0.6, 1.2);
  // Overlapping pieces of at most 2.5 m, each an elongated irregular blob on the ground.
  const int pieces = std::max(1, static_cast<int>(std::ceil(len / 2.5)));
  const double piece = len / pieces;
  const double heading = std::atan2(u.y(), u.x());
  for (int k = 0; k < pieces; ++k) {
    const Vector2d m = a + (k + 0.5) * piece * u;
    const double g = w.terrain.height(m.x(), m.y());
    const double h = height * rng.uniform(0.9, 1.1);
    // add_blob has axis-aligned radii: the hedge's own axes are along x/y for the town's streets;
    // for other directions the radii are rotated through their components.
    const double c = std::abs(std::cos(heading)), s = std::abs(std::sin(heading));
    const double along = piece * 0.6, across = thick / 2;
    const Vector3d radii(c * along + s * across, s * along + c * across, h / 2);
    w.mesh.add_blob(Vector3d(m.x(), m.y(), g + h / 2), radii, 0.12, 1, rng, obj, w.objects);
  }
}

void add_fence(World& w, Rng& rng, const Vector2d& a, const Vector2d& b, double min_height, double max_height) {
  const double len = (b - a).norm();
  if (len < 0.5) return;
  const Vector2d u = (b - a) / len;
  const double heading = std::atan2(u.y(), u.x());
  const bool wall = max_height <= 0 && rng.chance(0.4);
  const std::uint32_t obj = w.new_object(semantic_id::kFence, static_cast<float>(rng.uniform(0.35, 0.6)));
  // Chain-link, bars and pickets let part of the beams through; walls do not.
  if (!wall) w.objects[obj].transmission = static_cast<float>(rng.uniform(0.3, 0.7));
  const double h = max_height > 0 ? rng.uniform(min_height, max_height) : wall ? rng.uniform(0.8, 2.2) : rng.uniform(1.0, 1.8);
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

void add_clutter(World& w, Rng& rng, const Vector2d& xy, const Vector2d& along, double lift) {
  const double heading = std::atan2(along.y(), along.x());
  const double kind = rng.uniform();
  if (kind < 0.3) {
    // Wheelie bins, one to three side by side.
    const int n = rng.integer(1, 3);
    for (int k = 0; k < n; ++k) {
      const std::uint32_t obj = w.new_object(semantic_id::kOtherObject, static_cast<float>(rng.uniform(0.15, 0.6)));
      const Vector2d p = xy + (k * 0.75) * along;
      const double h = rng.uniform(0.9, 1.1);
      w.mesh.add_box(at_ground(w, p, lift + h / 2, heading), Vector3d(0.3, 0.35, h / 2), obj, w.objects);
      w.mesh.add_box(at_ground(w, p, lift + h + 0.02, heading), Vector3d(0.33, 0.4, 0.03), obj, w.objects);
    }
  } else if (kind < 0.5) {
    // Bench: seat, backrest, two legs.
    const std::uint32_t obj = w.new_object(semantic_id::kOtherObject, static_cast<float>(rng.uniform(0.3, 0.6)));
    const double l = rng.uniform(1.5, 2.2);
    Eigen::Isometry3d T = at_ground(w, xy, lift + 0.45, heading);
    w.mesh.add_box(T, Vector3d(l / 2, 0.22, 0.03), obj, w.objects);
    T = at_ground(w, xy, lift + 0.75, heading);
    T.translate(Vector3d(0, 0.22, 0));
    w.mesh.add_box(T, Vector3d(l / 2, 0.03, 0.2), obj, w.objects);
    for (double s : {-0.4, 0.4}) {
      Eigen::Isometry3d L = at_ground(w, xy + s * l * along, lift + 0.22, heading);
      w.mesh.add_box(L, Vector3d(0.04, 0.22, 0.23), obj, w.objects);
    }
  } else if (kind < 0.7) {
    // A row of bollards.
    const int n = rng.integer(2, 5);
    const double r = rng.uniform(0.07, 0.12), h = rng.uniform(0.8, 1.1), gap = rng.uniform(1.2, 1.8);
    for (int k = 0; k < n; ++k) {
      const std::uint32_t obj = w.new_object(semantic_id::kOtherObject, static_cast<float>(rng.uniform(0.3, 0.8)));
      w.mesh.add_prism(at_ground(w, xy + (k * gap) * along, lift - 0.1), r, h + 0.1, 8, obj, w.objects);
    }
  } else if (kind < 0.9) {
    // Bicycle leaning on its stand, along the street or across the sidewalk.
    const std::uint32_t obj = w.new_object(semantic_id::kBicycle, static_cast<float>(rng.uniform(0.3, 0.6)));
    w.objects[obj].transmission = 0.5f;  // spokes, frame tubes
    const double hb = heading + (rng.chance(0.5) ? 0.0 : M_PI / 2) + rng.uniform(-0.2, 0.2);
    const double r = rng.uniform(0.3, 0.36), wb = rng.uniform(1.0, 1.15);
    for (double s : {-wb / 2, wb / 2}) {
      Eigen::Isometry3d T = at_ground(w, xy, lift + r, hb);
      T.translate(Vector3d(s, 0, 0));
      w.mesh.add_wheel(T, r, 0.05, 12, obj, w.objects);
    }
    Eigen::Isometry3d T = at_ground(w, xy, lift + r + 0.3, hb);
    w.mesh.add_box(T, Vector3d(wb * 0.35, 0.02, 0.02), obj, w.objects);  // top tube
    T.translate(Vector3d(-wb * 0.25, 0, 0.15));
    w.mesh.add_box(T, Vector3d(0.12, 0.07, 0.03), obj, w.objects);  // saddle
    T = at_ground(w, xy, lift + r + 0.55, hb);
    T.translate(Vector3d(wb * 0.38, 0, 0));
    w.mesh.add_box(T, Vector3d(0.03, 0.3, 0.02), obj, w.objects);  // handlebar
  } else {
    add_sign(w, rng, xy, Vector2d(-along.y(), along.x()), lift);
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
