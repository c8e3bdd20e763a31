// Buildings along the inside of every block: varied footprints and heights, facades
// broken into sections with recesses, balconies with railings, bay windows, rooftop
// structures; gaps between buildings are yards, often fenced.

#include <algorithm>
#include <cmath>

#include "segmap/io/semantic_classes.hpp"
#include "segmap/sim/random.hpp"
#include "segmap/sim/world.hpp"

namespace segmap::sim {

namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

/// A frontage: origin, along-street direction u, into-block direction n.
struct Frame2 {
  Vector2d o, u, n;
  Vector2d at(double a, double b) const { return o + a * u + b * n; }
};

struct Builder {
  World& w;
  Rng& rng;
  Frame2 f;
  double ground = 0;

  // Axis-aligned box in frontage coordinates [a0,a1] x [b0,b1] x [z0,z1] (z above `ground`).
  void box(double a0, double a1, double b0, double b1, double z0, double z1, std::uint32_t obj) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    Eigen::Matrix3d R;
    R.col(0) << f.u, 0;
    R.col(1) << f.n, 0;
    R.col(2) << 0, 0, 1;
    T.linear() = R;
    const Vector2d c = f.at((a0 + a1) / 2, (b0 + b1) / 2);
    T.translation() = Vector3d(c.x(), c.y(), ground + (z0 + z1) / 2);
    w.mesh.add_box(T, Vector3d((a1 - a0) / 2, (b1 - b0) / 2, (z1 - z0) / 2), obj, w.objects);
  }

  void building(double a0, double width, double setback, double depth, double height) {
    const std::uint32_t obj = w.new_object(semantic_id::kBuilding, static_cast<float>(rng.uniform(0.3, 0.8)));
    double g = 1e9;
    for (double a : {a0, a0 + width})
      for (double b : {setback, setback + depth}) {
        const Vector2d p = f.at(a, b);
        g = std::min(g, w.terrain.height(p.x(), p.y()));
      }
    ground = g;
    const int sections = rng.integer(1, 3);
    double a = a0;
    for (int s = 0; s < sections; ++s) {
      const double ws = s + 1 == sections ? a0 + width - a : width / sections * rng.uniform(0.7, 1.3);
      const double recess = (sections > 1 && rng.chance(0.5)) ? rng.uniform(0.4, 1.6) : 0.0;
      const double hs = std::max(3.0, height + (rng.chance(0.5) ? rng.uniform(-3, 3) : 0.0));
      const double front = setback + recess;
      box(a, a + ws, front, setback + depth, -1.0, hs, obj);
      const int floors = static_cast<int>(hs / 3.0);
      // Balconies: a column of slabs with railings, sticking out of the facade.
      if (floors >= 3 && rng.chance(0.45)) {
        const double bw = rng.uniform(2.0, 3.5), ba = a + rng.uniform(0.5, std::max(0.6, ws - bw - 0.5));
        for (int fl = 1; fl < floors; ++fl) {
          if (!rng.chance(0.8)) continue;
          const double z = 3.0 * fl;
          box(ba, ba + bw, front - 1.2, front, z - 0.15, z, obj);
          box(ba, ba + bw, front - 1.2, front - 1.15, z, z + 1.0, obj);
        }
      }
      // Bay window spanning a few floors.
      if (floors >= 2 && rng.chance(0.3)) {
        const double bw = std::min(ws - 1.0, rng.uniform(2.0, 4.0));
        if (bw > 1.0) {
          const double ba = a + rng.uniform(0.5, std::max(0.6, ws - bw - 0.5));
          box(ba, ba + bw, front - 0.7, front, 3.0, std::min(hs - 0.5, 3.0 + 3.0 * rng.integer(1, 3)), obj);
        }
      }
      // Shop awning on the ground floor.
      if (rng.chance(0.2)) box(a + 0.3, a + ws - 0.3, front - 1.5, front, 2.6, 2.8, obj);
      // Rooftop structure or parapet.
      if (rng.chance(0.35)) {
        const double rw = ws * rng.uniform(0.3, 0.6), rd = (depth - recess) * rng.uniform(0.3, 0.6);
        const double ra = a + rng.uniform(0.0, ws - rw), rb = front + rng.uniform(0.0, depth - recess - rd);
        box(ra, ra + rw, rb, rb + rd, hs, hs + rng.uniform(2.0, 3.5), obj);
      } else if (rng.chance(0.5)) {
        box(a, a + ws, front, front + 0.3, hs, hs + 0.8, obj);
      }
      a += ws;
    }
  }
};

/// The front yard of a building [a, a + width] standing `setback` back: a lawn (terrain), lined by a
/// hedge or a low fence with an entrance, bushes by the facade, often a tree, sometimes a hedge
/// along the property line.
void front_yard(World& w, Rng& rng, const Frame2& f, double a, double width, double setback) {
  const auto& c = w.config;
  const double gate = a + width * rng.uniform(0.3, 0.7);
  if (rng.chance(c.hedge_prob)) {
    const double h = rng.uniform(0.8, 1.9);
    add_hedge(w, rng, f.at(a + 0.4, 0.6), f.at(gate - 0.8, 0.6), h);
    add_hedge(w, rng, f.at(gate + 0.8, 0.6), f.at(a + width - 0.4, 0.6), h);
  } else if (rng.chance(0.4)) {
    add_fence(w, rng, f.at(a + 0.2, 0.3), f.at(gate - 0.6, 0.3), 0.6, 1.2);
    add_fence(w, rng, f.at(gate + 0.6, 0.3), f.at(a + width - 0.2, 0.3), 0.6, 1.2);
  }
  const int bushes = rng.integer(1, 4);
  for (int k = 0; k < bushes; ++k)
    add_bush(w, rng, f.at(a + rng.uniform(1.0, width - 1.0), setback - rng.uniform(0.7, 1.5)), rng.uniform(0.4, 1.0));
  if (rng.chance(0.65)) add_tree(w, rng, f.at(a + rng.uniform(2.0, width - 2.0), rng.uniform(2.0, setback - 1.5)), rng.uniform(0.6, 1.3));
  if (rng.chance(c.hedge_prob * 0.5)) add_hedge(w, rng, f.at(a + 0.4, 1.2), f.at(a + 0.4, setback - 0.3), rng.uniform(1.0, 2.0));
}

void frontage(World& w, Rng& rng, const Frame2& f, double start, double end, double max_depth) {
  const auto& c = w.config;
  Builder b{w, rng, f};
  double a = start + rng.uniform(0.0, 3.0);
  while (a < end - 6.0) {
    const double width = std::min(end - a, rng.uniform(10.0, 28.0));
    if (width < 6.0) break;
    const bool yard = max_depth > 16.0 && rng.chance(c.front_yard_prob);
    const double setback = yard ? rng.uniform(4.0, 9.0) : rng.chance(0.5) ? rng.uniform(0.0, 0.5) : rng.uniform(1.0, 4.0);
    const double depth = std::max(6.0, std::min(max_depth - setback, rng.uniform(10.0, 22.0)));
    const double height = rng.uniform(c.building_min_height_m, std::max(c.building_min_height_m, c.building_max_height_m));
    b.building(a, width, setback, depth, height);
    if (yard) front_yard(w, rng, f, a, width, setback);
    else if (setback > 2.0 && rng.chance(0.4)) add_bush(w, rng, f.at(a + rng.uniform(1.0, width - 1.0), setback / 2), rng.uniform(0.5, 1.0));
    a += width;
    if (rng.chance(c.building_gap_prob)) {
      const double gap = std::min(end - a, rng.uniform(3.0, 12.0));
      if (gap > 1.0 && rng.chance(c.fence_prob)) add_fence(w, rng, f.at(a + 0.2, 0.3), f.at(a + gap - 0.2, 0.3));
      if (gap > 4.0 && rng.chance(0.5)) add_tree(w, rng, f.at(a + gap / 2, rng.uniform(2.0, 6.0)), rng.uniform(0.8, 1.2));
      a += gap;
    }
  }
}

void park(World& w, Rng& rng, const Eigen::AlignedBox2d& lot) {
  const Vector2d size = lot.sizes();
  const int trees = static_cast<int>(size.prod() / 220.0);
  for (int k = 0; k < trees; ++k)
    add_tree(w, rng, lot.min() + Vector2d(rng.uniform(2, size.x() - 2), rng.uniform(2, size.y() - 2)), rng.uniform(0.8, 1.4));
  const int bushes = static_cast<int>(size.prod() / 500.0);
  for (int k = 0; k < bushes; ++k)
    add_bush(w, rng, lot.min() + Vector2d(rng.uniform(1, size.x() - 1), rng.uniform(1, size.y() - 1)), rng.uniform(0.5, 1.3));
  // Shrub beds: a few bushes close together.
  const int beds = static_cast<int>(size.prod() / 1500.0);
  for (int k = 0; k < beds; ++k) {
    const Vector2d m = lot.min() + Vector2d(rng.uniform(3, size.x() - 3), rng.uniform(3, size.y() - 3));
    const int n = rng.integer(3, 6);
    for (int q = 0; q < n; ++q) add_bush(w, rng, m + Vector2d(rng.uniform(-2, 2), rng.uniform(-2, 2)), rng.uniform(0.4, 0.8));
  }
  if (rng.chance(w.config.hedge_prob)) {
    const Vector2d a = lot.min() + Vector2d(0.8, 0.8), c = lot.max() - Vector2d(0.8, 0.8);
    const Vector2d b(c.x(), a.y()), d(a.x(), c.y());
    const double h = rng.uniform(1.0, 2.0);
    for (auto [p, q] : {std::pair{a, b}, std::pair{b, c}, std::pair{c, d}, std::pair{d, a}}) {
      const Vector2d m = (p + q) / 2, dir = (q - p).normalized();
      add_hedge(w, rng, p, m - 2.5 * dir, h);
      add_hedge(w, rng, m + 2.5 * dir, q, h);
    }
  } else if (rng.chance(w.config.fence_prob)) {
    const Vector2d a = lot.min() + Vector2d(0.3, 0.3), c = lot.max() - Vector2d(0.3, 0.3);
    const Vector2d b(c.x(), a.y()), d(a.x(), c.y());
    // Each side with an entrance gap in the middle.
    for (auto [p, q] : {std::pair{a, b}, std::pair{b, c}, std::pair{c, d}, std::pair{d, a}}) {
      const Vector2d m = (p + q) / 2, dir = (q - p).normalized();
      add_fence(w, rng, p, m - 2.0 * dir);
      add_fence(w, rng, m + 2.0 * dir, q);
    }
  }
}

}  // namespace

void add_buildings(World& w, Rng& rng) {
  for (int i = 0; i + 1 < w.grid.nx(); ++i)
    for (int j = 0; j + 1 < w.grid.ny(); ++j) {
      const auto lot = block_lot(w, i, j);
      const Vector2d lo = lot.min(), hi = lot.max(), size = lot.sizes();
      if (size.minCoeff() < 8.0) continue;
      if (is_park(w, i, j)) {
        park(w, rng, lot);
        continue;
      }
      const double D = std::min(22.0, size.minCoeff() / 2 - 1.0);
      frontage(w, rng, {lo, {1, 0}, {0, 1}}, 0, size.x(), D);
      frontage(w, rng, {hi, {-1, 0}, {0, -1}}, 0, size.x(), D);
      frontage(w, rng, {{lo.x(), hi.y()}, {0, -1}, {1, 0}}, D + 1, size.y() - D - 1, D);
      frontage(w, rng, {{hi.x(), lo.y()}, {0, 1}, {-1, 0}}, D + 1, size.y() - D - 1, D);
    }
  // One row of buildings facing the outermost streets from outside, within the margin.
  const double e = w.config.road_width_m / 2 + w.config.sidewalk_width_m;
  const double D = std::min(20.0, w.config.margin_m - 2.0);
  if (D < 6.0) return;
  const auto& xs = w.grid.xs;
  const auto& ys = w.grid.ys;
  for (std::size_t i = 0; i + 1 < xs.size(); ++i) {
    const double x0 = xs[i] + e, x1 = xs[i + 1] - e;
    if (!rng.chance(0.8)) continue;
    frontage(w, rng, {{x1, ys.front() - e}, {-1, 0}, {0, -1}}, 0, x1 - x0, D);
    frontage(w, rng, {{x0, ys.back() + e}, {1, 0}, {0, 1}}, 0, x1 - x0, D);
  }
  for (std::size_t j = 0; j + 1 < ys.size(); ++j) {
    const double y0 = ys[j] + e, y1 = ys[j + 1] - e;
    if (!rng.chance(0.8)) continue;
    frontage(w, rng, {{xs.front() - e, y0}, {0, 1}, {-1, 0}}, 0, y1 - y0, D);
    frontage(w, rng, {{xs.back() + e, y1}, {0, -1}, {1, 0}}, 0, y1 - y0, D);
  }
}

}  // namespace segmap::sim
