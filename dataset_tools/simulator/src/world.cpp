// The town as a whole, and its ground: terrain, road surface, raised sidewalks with curbs.

#include <algorithm>
#include <cmath>

#include "segmap/common/error.hpp"
#include "segmap/io/semantic_classes.hpp"
#include "segmap/sim/random.hpp"
#include "segmap/sim/world.hpp"

namespace segmap::sim {

std::uint16_t World::new_instance() {
  if (next_instance > 65535)
    throw ConfigError("the town needs more than 65535 instance ids: make world.blocks_x/blocks_y smaller");
  return static_cast<std::uint16_t>(next_instance++);
}

std::uint32_t World::new_object(std::uint16_t semantic, float reflectivity, bool with_instance) {
  return add_object(objects, semantic, with_instance ? new_instance() : 0, reflectivity);
}

Eigen::AlignedBox2d block_lot(const World& w, int i, int j) {
  const double e = w.config.road_width_m / 2 + w.config.sidewalk_width_m;
  const Eigen::Vector2d lo = w.grid.node(i, j), hi = w.grid.node(i + 1, j + 1);
  return {lo + Eigen::Vector2d(e, e), hi - Eigen::Vector2d(e, e)};
}

bool is_park(const World& w, int i, int j) {
  return unit_from_hash(hash_of(w.seed, 0x9a7c, i, j)) < w.config.park_fraction;
}

void add_ground(World& w) {
  const auto& c = w.config;
  const double hw = c.road_width_m / 2;
  const double x0 = w.grid.xs.front() - c.margin_m, x1 = w.grid.xs.back() + c.margin_m;
  const double y0 = w.grid.ys.front() - c.margin_m, y1 = w.grid.ys.back() + c.margin_m;
  // Grid lines: every `step` metres plus the road edges, so that each cell is all road or none.
  const double step = 5.0;
  auto lines = [&](double lo, double hi, const std::vector<double>& streets) {
    std::vector<double> v;
    for (double t = lo; t < hi; t += step) v.push_back(t);
    v.push_back(hi);
    for (double s : streets) {
      v.push_back(s - hw);
      v.push_back(s + hw);
    }
    std::sort(v.begin(), v.end());
    std::vector<double> u;
    for (double t : v)
      if (u.empty() || t - u.back() > 0.05) u.push_back(t);
    return u;
  };
  const auto gx = lines(x0, x1, w.grid.xs), gy = lines(y0, y1, w.grid.ys);
  // Asphalt and grass vary from patch to patch (repairs, wear, wet and dry ground): a few
  // materials of each, picked per ground cell.
  const float road_refl[5] = {0.12f, 0.25f, 0.38f, 0.45f, 0.52f};
  const float terrain_refl[3] = {0.35f, 0.55f, 0.7f};
  std::uint32_t road[5], terrain[3];
  for (int k = 0; k < 5; ++k) road[k] = w.new_object(semantic_id::kRoad, road_refl[k], false);
  for (int k = 0; k < 3; ++k) terrain[k] = w.new_object(semantic_id::kTerrain, terrain_refl[k], false);
  const double tx0 = w.grid.xs.front() - hw, tx1 = w.grid.xs.back() + hw;
  const double ty0 = w.grid.ys.front() - hw, ty1 = w.grid.ys.back() + hw;
  auto on_street = [&](double x, double y) {
    if (x < tx0 || x > tx1 || y < ty0 || y > ty1) return false;
    for (double s : w.grid.xs)
      if (std::abs(x - s) < hw) return true;
    for (double s : w.grid.ys)
      if (std::abs(y - s) < hw) return true;
    return false;
  };
  auto P = [&](double x, double y) {
    return Eigen::Vector3f(static_cast<float>(x), static_cast<float>(y), static_cast<float>(w.terrain.height(x, y)));
  };
  for (std::size_t i = 0; i + 1 < gx.size(); ++i)
    for (std::size_t j = 0; j + 1 < gy.size(); ++j) {
      const double cx = (gx[i] + gx[i + 1]) / 2, cy = (gy[j] + gy[j + 1]) / 2;
      const std::uint64_t h = hash_of(w.seed, 0x9a7d, i, j);
      const std::uint32_t obj = on_street(cx, cy) ? road[h % 5] : terrain[h % 3];
      w.mesh.add_quad(P(gx[i], gy[j]), P(gx[i + 1], gy[j]), P(gx[i + 1], gy[j + 1]), P(gx[i], gy[j + 1]), obj, w.objects);
    }
  // Sidewalks: raised strips around every block; their sides are the curbs.
  const std::uint32_t sidewalk = w.new_object(semantic_id::kSidewalk, 0.5f, false);
  const double sw = c.sidewalk_width_m, ch = c.curb_height_m;
  for (int i = 0; i + 1 < w.grid.nx(); ++i)
    for (int j = 0; j + 1 < w.grid.ny(); ++j) {
      const double bx0 = w.grid.xs[i] + hw, bx1 = w.grid.xs[i + 1] - hw;
      const double by0 = w.grid.ys[j] + hw, by1 = w.grid.ys[j + 1] - hw;
      const HeightFn h = &Terrain::height_fn;
      w.mesh.add_draped_rect(bx0, bx1, by0, by0 + sw, ch, step, true, h, &w.terrain, sidewalk, w.objects);
      w.mesh.add_draped_rect(bx0, bx1, by1 - sw, by1, ch, step, true, h, &w.terrain, sidewalk, w.objects);
      w.mesh.add_draped_rect(bx0, bx0 + sw, by0 + sw, by1 - sw, ch, step, true, h, &w.terrain, sidewalk, w.objects);
      w.mesh.add_draped_rect(bx1 - sw, bx1, by0 + sw, by1 - sw, ch, step, true, h, &w.terrain, sidewalk, w.objects);
    }
  // Outside the outermost streets the town goes on: sidewalks there too.
  {
    const HeightFn h = &Terrain::height_fn;
    const double ax = w.grid.xs.front() - hw, bx = w.grid.xs.back() + hw;
    const double ay = w.grid.ys.front() - hw, by = w.grid.ys.back() + hw;
    w.mesh.add_draped_rect(ax - sw, bx + sw, ay - sw, ay, ch, step, true, h, &w.terrain, sidewalk, w.objects);
    w.mesh.add_draped_rect(ax - sw, bx + sw, by, by + sw, ch, step, true, h, &w.terrain, sidewalk, w.objects);
    w.mesh.add_draped_rect(ax - sw, ax, ay, by, ch, step, true, h, &w.terrain, sidewalk, w.objects);
    w.mesh.add_draped_rect(bx, bx + sw, ay, by, ch, step, true, h, &w.terrain, sidewalk, w.objects);
  }
}

World generate_world(const WorldConfig& config, std::uint64_t seed) {
  World w;
  w.config = config;
  w.seed = seed;
  Rng rng(hash_of(seed, 0x7019));
  w.terrain.amplitude = config.terrain_amplitude_m;
  w.terrain.wavelength = config.terrain_wavelength_m;
  for (double& p : w.terrain.phase) p = rng.uniform(0, 2 * M_PI);
  const double lo = config.block_min_m, hi = config.block_max_m;
  if (!(lo <= hi))
    throw ConfigError("world.block_min_m (" + std::to_string(lo) + ") is above world.block_max_m (" +
                      std::to_string(hi) + ")");
  w.grid.xs.push_back(0);
  for (int i = 0; i < config.blocks_x; ++i) w.grid.xs.push_back(w.grid.xs.back() + rng.uniform(lo, hi));
  w.grid.ys.push_back(0);
  for (int j = 0; j < config.blocks_y; ++j) w.grid.ys.push_back(w.grid.ys.back() + rng.uniform(lo, hi));
  add_ground(w);
  // Each part draws from its own stream, so that changing one part leaves the others alone.
  Rng rb(hash_of(seed, 0xb1d6)), rs(hash_of(seed, 0x57ee)), rp(hash_of(seed, 0xca75));
  add_buildings(w, rb);
  add_street_objects(w, rs);
  add_parking(w, rp);
  return w;
}

}  // namespace segmap::sim
