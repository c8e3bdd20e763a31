// The sensor-effect augmentations (visibility, jitter, resampling, scan lines, holes, ground remnants) against slow
// oracles, their seeding, the defaults leaving the batches as they were, and their config keys.

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <set>

#include "segmap/app/yaml_config.hpp"
#include "segmap/common/error.hpp"
#include "segmap/trainer/augmentation.hpp"
#include "segmap/trainer/batches.hpp"
#include "segmap/trainer/training.hpp"
#include "synthetic.hpp"
#include "tiny_config.hpp"

using namespace segmap;
using namespace segmap::trainer;
using Catch::Matchers::Contains;

namespace {

using Points = std::vector<Eigen::Vector3f>;

// The surface of a box of nx x ny x nz map cells with its lowest cell at `at` (no bottom face, as after
// ground removal), one point per cell at its centre +-0.03 m, as the local map's voxel means.
Points lattice_box(int nx, int ny, int nz, Eigen::Vector3i at, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> off(-0.03, 0.03);
  Points pts;
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j)
      for (int k = 0; k < nz; ++k) {
        if (!(i == 0 || i == nx - 1 || j == 0 || j == ny - 1 || k == nz - 1)) continue;
        const Eigen::Vector3d c((at.x() + i + 0.5) * kMapVoxelM, (at.y() + j + 0.5) * kMapVoxelM,
                                (at.z() + k + 0.5) * kMapVoxelM);
        pts.push_back((c + Eigen::Vector3d(off(rng), off(rng), off(rng))).cast<float>());
      }
  return pts;
}

// A parked car (4 x 1.8 x 1.5 m) and a wall (1 cell thick, 4 m long, 3 m high) somewhere in the world.
Points car() { return lattice_box(40, 18, 15, {1000, -500, 3}, 1); }
Points wall() { return lattice_box(1, 40, 30, {1000, 500, 0}, 2); }

double lowest(const Points& pts) {
  double z = 1e30;
  for (const auto& p : pts) z = std::min(z, static_cast<double>(p.z()));
  return z;
}

std::int64_t cell(double x, double side) { return static_cast<std::int64_t>(std::floor(x / side)); }

AugmentationConfig all_off() {
  AugmentationConfig a;
  a.rotate = false;
  a.max_removed_fraction = 0;
  a.max_occluded_fraction = 0;
  return a;
}

}  // namespace

TEST_CASE("jitter adds zero-mean Gaussian noise of the configured sigma to every coordinate", "[trainer][augmentation]") {
  const auto in = lattice_box(1, 60, 60, {0, 0, 0}, 3);  // 3600 points
  const double sigma = 0.05;
  std::mt19937_64 rng(4);
  const auto out = jitter_points(in, sigma, rng);
  REQUIRE(out.size() == in.size());
  const double n = static_cast<double>(in.size());
  for (int a = 0; a < 3; ++a) {
    double sum = 0, sq = 0, within = 0;
    for (std::size_t i = 0; i < in.size(); ++i) {
      const double d = static_cast<double>(out[i][a]) - in[i][a];
      sum += d;
      sq += d * d;
      within += std::abs(d) <= sigma;
    }
    const double mean = sum / n, sd = std::sqrt(sq / n - mean * mean);
    INFO("axis " << a << " mean " << mean << " sd " << sd << " within 1 sd " << within / n);
    CHECK(std::abs(mean) < 4 * sigma / std::sqrt(n));
    CHECK(std::abs(sd - sigma) < 4 * sigma / std::sqrt(2 * n));
    CHECK(std::abs(within / n - 0.6827) < 4 * std::sqrt(0.6827 * 0.3173 / n));  // Gaussian, not uniform
  }
  std::mt19937_64 again(4);
  CHECK(jitter_points(in, sigma, again) == out);
}

TEST_CASE("resampling keeps one point per occupied voxel, at the centroid of its points", "[trainer][augmentation]") {
  const auto in = car();
  std::mt19937_64 rng(5);
  for (int t = 0; t < 6; ++t) {
    const double side = 0.1 + 0.05 * t;
    const Eigen::Vector3d origin(side * 0.37 * t, side * 0.11, -side * 0.73);
    const auto out = resample_points(in, side, origin);
    INFO("side " << side << ": " << in.size() << " -> " << out.size());
    const auto key = [&](const Eigen::Vector3f& p) {
      const Eigen::Vector3d q = p.cast<double>() - origin;
      return std::array<std::int64_t, 3>{cell(q.x(), side), cell(q.y(), side), cell(q.z(), side)};
    };
    std::set<std::array<std::int64_t, 3>> out_keys, in_keys;
    for (const auto& p : in) in_keys.insert(key(p));
    for (const auto& o : out) {
      CHECK(out_keys.insert(key(o)).second);  // no two output points in one voxel
      // The voxel holds input points, and the output point is their centroid.
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      int count = 0;
      for (const auto& p : in)
        if (key(p) == key(o)) sum += p.cast<double>(), ++count;
      REQUIRE(count > 0);
      CHECK((sum / count - o.cast<double>()).norm() < 1e-4);
    }
    CHECK(out_keys == in_keys);  // every occupied voxel has its point
    if (side > 0.2) CHECK(out.size() < in.size() / 2);
  }
}

TEST_CASE("scan lines keep exactly the points whose map cell a beam's cone crosses", "[trainer][augmentation]") {
  auto cfg = all_off();
  cfg.scanline_probability = 1;
  cfg.min_scanline_range_m = 20;
  cfg.max_scanline_range_m = 40;
  int thinned = 0;
  for (const auto& in : {car(), wall()}) {
    Eigen::Vector2d c = Eigen::Vector2d::Zero();
    for (const auto& p : in) c += p.head<2>().cast<double>();
    c /= static_cast<double>(in.size());
    for (std::uint64_t seed = 0; seed < 12; ++seed) {
      std::mt19937_64 rng(seed);
      const auto s = draw_scanlines(in, cfg, rng);
      const double range = (s.sensor.head<2>() - c).norm();
      CHECK(range >= 20 - 1e-9);
      CHECK(range <= 40 + 1e-9);
      CHECK(s.sensor.z() == Approx(lowest(in) + kScanlineSensorHeightM));
      CHECK(s.spacing_rad >= cfg.min_scanline_spacing_deg * M_PI / 180 - 1e-12);
      CHECK(s.spacing_rad <= cfg.max_scanline_spacing_deg * M_PI / 180 + 1e-12);
      CHECK(s.phase_rad >= 0);
      CHECK(s.phase_rad < s.spacing_rad);
      // Oracle: try every beam of the half sphere.
      const int beams = static_cast<int>(std::ceil(0.5 * M_PI / s.spacing_rad)) + 1;
      Points expected;
      for (const auto& p : in) {
        const double d = std::hypot(p.x() - s.sensor.x(), p.y() - s.sensor.y());
        const double dz = (std::floor(p.z() / kMapVoxelM) + 0.5) * kMapVoxelM - s.sensor.z();
        bool on = false;
        for (int k = -beams; k <= beams && !on; ++k) {
          const double e = s.phase_rad + k * s.spacing_rad;
          on = std::abs(e) < 0.5 * M_PI && std::abs(dz - d * std::tan(e)) <= 0.5 * kMapVoxelM;
        }
        if (on) expected.push_back(p);
      }
      const auto out = keep_scanlines(in, s);
      INFO("seed " << seed << ": " << in.size() << " -> " << out.size());
      if (expected.empty()) CHECK(out == in);
      else CHECK(out == expected);
      thinned += !expected.empty() && expected.size() < in.size() / 2;
    }
  }
  CHECK(thinned >= 12);  // beams 0.1-0.35 m apart at 20-40 m: most draws remove most points
  // Beams closer than a voxel keep everything.
  ScanlinePattern dense;
  dense.sensor = {100, -40, 2};
  dense.spacing_rad = 0.1 * M_PI / 180;
  const auto in = car();
  CHECK(keep_scanlines(in, dense) == in);
}

TEST_CASE("holes remove exactly the points inside vertical cylinders on the segment", "[trainer][augmentation]") {
  auto cfg = all_off();
  cfg.max_holes = 4;
  cfg.max_hole_radius_m = 0.6;
  const auto in = car();
  std::set<std::size_t> counts;
  for (std::uint64_t seed = 0; seed < 40; ++seed) {
    std::mt19937_64 rng(seed);
    const auto holes = draw_holes(in, cfg, rng);
    counts.insert(holes.size());
    CHECK(holes.size() <= 4u);
    for (const auto& h : holes) {
      CHECK(h.radius_m >= 0.1);
      CHECK(h.radius_m <= 0.6);
      // Centred on the x-y of a point of the segment.
      CHECK(std::any_of(in.begin(), in.end(), [&](const Eigen::Vector3f& p) {
        return (p.head<2>().cast<double>() - h.centre).norm() < 1e-9;
      }));
    }
    Points expected;
    for (const auto& p : in) {
      bool inside = false;
      for (const auto& h : holes) inside = inside || std::hypot(p.x() - h.centre.x(), p.y() - h.centre.y()) < h.radius_m;
      if (!inside) expected.push_back(p);
    }
    CHECK(cut_holes(in, holes) == expected);
  }
  CHECK(counts == std::set<std::size_t>{0, 1, 2, 3, 4});
  // Holes that would take every point are not cut.
  Hole all;
  all.centre = in[0].head<2>().cast<double>();
  all.radius_m = 100;
  CHECK(cut_holes(in, {all}) == in);
}

TEST_CASE("a ground remnant is horizontal at the bottom, beyond the footprint on the chosen side", "[trainer][augmentation]") {
  const double v = kMapVoxelM;
  SECTION("next to a wall, facing it: the strip of cells in front of it") {
    const auto in = wall();  // cells x = 1000, y = 500..539, z = 0..29
    std::mt19937_64 rng(6);
    const auto out = add_ground_remnant(in, 0.0, 0.55, rng);
    REQUIRE(out.size() > in.size());
    CHECK(Points(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(in.size())) == in);
    std::set<std::pair<std::int64_t, std::int64_t>> cells;
    for (std::size_t i = in.size(); i < out.size(); ++i) {
      const auto ix = cell(out[i].x(), v), iy = cell(out[i].y(), v);
      CHECK(cells.insert({ix, iy}).second);
      CHECK(ix >= 1001);
      CHECK(ix <= 1005);
      CHECK(iy >= 499);
      CHECK(iy <= 540);
    }
    CHECK(cells.size() >= 5u * 40u);
    CHECK(cells.size() <= 5u * 42u);
  }
  SECTION("around a car, any direction") {
    const auto in = car();
    const double z0 = lowest(in);
    std::vector<Eigen::Vector2d> footprint;  // cell centres of the points near the bottom
    std::set<std::pair<std::int64_t, std::int64_t>> footprint_cells;
    for (const auto& p : in)
      if (p.z() <= z0 + kGroundFootprintBandM && footprint_cells.insert({cell(p.x(), v), cell(p.y(), v)}).second)
        footprint.emplace_back((cell(p.x(), v) + 0.5) * v, (cell(p.y(), v) + 0.5) * v);
    std::mt19937_64 rng(7);
    for (int t = 0; t < 8; ++t) {
      const double dir = -M_PI + 2 * M_PI * (t + 0.3) / 8, extent = 0.3 + 0.15 * t;
      const auto out = add_ground_remnant(in, dir, extent, rng);
      INFO("direction " << dir << " extent " << extent << ": " << out.size() - in.size() << " ground points");
      REQUIRE(out.size() > in.size() + 20);
      CHECK(Points(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(in.size())) == in);
      const Eigen::Vector2d u(std::cos(dir), std::sin(dir)), w(-u.y(), u.x());
      std::set<std::pair<std::int64_t, std::int64_t>> cells;
      for (std::size_t i = in.size(); i < out.size(); ++i) {
        const auto& a = out[i];
        CHECK(std::abs(a.z() - z0) <= 0.2 * v + 1e-6);  // horizontal, at the bottom
        const std::pair<std::int64_t, std::int64_t> k{cell(a.x(), v), cell(a.y(), v)};
        CHECK(cells.insert(k).second);  // one point per cell
        CHECK(footprint_cells.count(k) == 0);
        const Eigen::Vector2d c((k.first + 0.5) * v, (k.second + 0.5) * v);
        CHECK((a.head<2>().cast<double>() - c).cwiseAbs().maxCoeff() <= 0.25 * v + 1e-6);
        // Within `extent` beyond a footprint cell alongside, and no footprint cell right beside it further out.
        bool reached = false, passed = false;
        for (const auto& f : footprint) {
          const double along = (c - f).dot(u), side = std::abs((c - f).dot(w));
          reached = reached || (side < 2 * 0.5 * v + 1e-9 && along > 0 && along <= extent + 1e-9);
          passed = passed || (side < 0.49 * v && along <= 0);
        }
        CHECK(reached);
        CHECK_FALSE(passed);
      }
    }
  }
}

TEST_CASE("visibility keeps what a virtual sensor sees: the near faces, not the far ones", "[trainer][augmentation]") {
  // A 2 x 1 x 1.5 m box centred on the origin in x-y, seen from 15 m along +x at sensor height.
  const int nx = 20, ny = 10, nz = 15;
  const Points box = lattice_box(nx, ny, nz, {-10, -5, 0}, 3);
  const Eigen::Vector3d sensor(15.0, 0.0, 1.73);
  const Points seen = visible_from(box, sensor);
  REQUIRE(!seen.empty());
  const std::set<std::tuple<float, float, float>> kept = [&] {
    std::set<std::tuple<float, float, float>> k;
    for (const auto& p : seen) k.insert({p.x(), p.y(), p.z()});
    return k;
  }();
  std::size_t front = 0, back = 0;
  for (const auto& p : box) {
    const int i = int(std::floor(p.x() / kMapVoxelM)) + 10, j = int(std::floor(p.y() / kMapVoxelM)) + 5,
              k = int(std::floor(p.z() / kMapVoxelM));
    const bool is_kept = kept.count({p.x(), p.y(), p.z()}) > 0;
    if (i == nx - 1) {  // the face towards the sensor
      CHECK(is_kept);
      ++front;
    } else if (i == 0 && j >= 1 && j <= ny - 2 && k <= nz - 2) {  // the face behind the box
      CHECK_FALSE(is_kept);
      ++back;
    }
  }
  CHECK(front == std::size_t(ny * nz));
  CHECK(back == std::size_t((ny - 2) * (nz - 1)));
  // Oracle for what stays: every point with no other point nearer to the sensor (by more than the
  // tolerance) within 0.3 m of its line of sight is kept.
  for (const auto& p : box) {
    const Eigen::Vector3d v = p.cast<double>() - sensor;
    bool clear = true;
    for (const auto& q : box) {
      const Eigen::Vector3d w = q.cast<double>() - sensor;
      if (w.norm() >= v.norm() - kVisibilityToleranceM) continue;
      if ((w - v.normalized() * w.dot(v.normalized())).norm() < 0.3) { clear = false; break; }
    }
    if (clear) CHECK(kept.count({p.x(), p.y(), p.z()}) == 1);
  }
  // A wall facing the sensor is seen whole.
  Points wall;
  for (int j = 0; j < 30; ++j)
    for (int k = 0; k < 20; ++k) wall.push_back(Eigen::Vector3f(0.05f, (j - 15 + 0.5f) * 0.1f, (k + 0.5f) * 0.1f));
  CHECK(visible_from(wall, sensor).size() == wall.size());
  // Drawn from the configured ranges, 1.73 m above the lowest point.
  AugmentationConfig cfg;
  cfg.min_view_range_m = 8, cfg.max_view_range_m = 9;
  std::mt19937_64 rng(5);
  for (int t = 0; t < 20; ++t) {
    const Eigen::Vector3d s = draw_viewpoint(box, cfg, rng);
    CHECK(s.head<2>().norm() >= 8 - 0.01);
    CHECK(s.head<2>().norm() <= 9 + 0.01);
    CHECK(s.z() == Approx(1.73 + 0.05).margin(0.031));
  }
}

TEST_CASE("sensor effects: off by default, seeded per sample, independent streams, never empty", "[trainer][augmentation]") {
  const auto in = car();
  AugmentationConfig defaults;
  CHECK_FALSE(has_sensor_effects(defaults));
  CHECK(augment_sensor_effects(in, defaults, 3) == in);
  // Ranges changed but every effect still off: nothing happens either.
  auto ranges = defaults;
  ranges.max_resample_voxel_m = 0.8;
  ranges.min_scanline_range_m = 30;
  ranges.max_hole_radius_m = 2;
  CHECK_FALSE(has_sensor_effects(ranges));
  CHECK(augment_sensor_effects(in, ranges, 3) == in);

  auto jitter = defaults, resample = defaults, scan = defaults, holes = defaults, ground = defaults;
  jitter.jitter_sigma_m = 0.02;
  resample.resample_probability = 1;
  scan.scanline_probability = 1;
  scan.min_scanline_range_m = 25;
  holes.max_holes = 3;
  ground.ground_remnant_probability = 1;
  for (const auto* c : {&jitter, &resample, &scan, &holes, &ground}) {
    CHECK(has_sensor_effects(*c));
    int changed = 0, other_seed_differs = 0;
    for (std::uint64_t seed = 0; seed < 8; ++seed) {
      const auto a = augment_sensor_effects(in, *c, seed);
      CHECK(a == augment_sensor_effects(in, *c, seed));
      changed += a != in;
      other_seed_differs += a != augment_sensor_effects(in, *c, seed + 100);
    }
    CHECK(changed >= 4);  // holes: U{0, ..., 3} of them, so a draw may have none
    CHECK(other_seed_differs >= 4);
  }
  // Each effect has its own stream: jitter on top moves the points the others keep, by jitter only.
  for (const auto* c : {&scan, &holes, &ground, &resample}) {
    auto with = *c;
    with.jitter_sigma_m = 0.001;
    for (std::uint64_t seed = 0; seed < 3; ++seed) {
      const auto a = augment_sensor_effects(in, *c, seed), b = augment_sensor_effects(in, with, seed);
      REQUIRE(a.size() == b.size());
      double worst = 0;
      for (std::size_t i = 0; i < a.size(); ++i) worst = std::max(worst, static_cast<double>((a[i] - b[i]).norm()));
      CHECK(worst < 0.01);
    }
  }
  // At least one point, whatever the draws.
  AugmentationConfig all;
  all.jitter_sigma_m = 0.2;
  all.resample_probability = 1;
  all.max_resample_voxel_m = 1;
  all.scanline_probability = 1;
  all.max_holes = 16;
  all.max_hole_radius_m = 5;
  all.ground_remnant_probability = 1;
  const Points one{Eigen::Vector3f(1, 2, 3)}, two{Eigen::Vector3f(1, 2, 3), Eigen::Vector3f(1.1f, 2, 3)},
      five(in.begin(), in.begin() + 5);
  for (const Points& small : {one, two, five})
    for (std::uint64_t seed = 0; seed < 30; ++seed) {
      CHECK_FALSE(augment_sensor_effects(small, all, seed).empty());
      std::mt19937_64 rng(seed);
      CHECK_FALSE(augment_points(augment_sensor_effects(small, all, seed), all, rng).empty());
    }
}

TEST_CASE("build_batch with the sensor effects off is the removal, occlusion, rotation and flip pipeline", "[trainer][augmentation]") {
  const auto data = test::synthetic_dataset(3, 6, 0);
  auto cfg = test::tiny_config();
  const auto& pre = cfg.preprocessing;
  const std::size_t cells = pre.cells();
  std::vector<std::uint32_t> obs;
  for (std::uint32_t i = 0; i < data.observations.size(); ++i) obs.push_back(i);
  const std::uint64_t seed = 21;
  for (double flip : {0.0, 0.5}) {
    auto aug = cfg.augmentation;
    aug.flip_probability = flip;
    // The pipeline without sensor effects, written out.
    std::vector<float> oracle(obs.size() * cells);
    for (std::size_t i = 0; i < obs.size(); ++i) {
      std::mt19937_64 rng(mix_seed(seed, i));
      description::voxelize_segment(augment_points(data.observations[obs[i]].points, aug, rng), pre,
                                    &oracle[i * cells]);
      if (draw_flip(aug, mix_seed(seed, i, 0xf11b))) rotate_grid_180(&oracle[i * cells], pre);
    }
    Batch plain, ranges;
    build_batch(data, obs, pre, &aug, seed, plain);
    CHECK(plain.voxels == oracle);
    auto off = aug;  // every effect off, their other keys changed
    off.max_resample_voxel_m = 0.9;
    off.max_scanline_spacing_deg = 2;
    off.max_hole_radius_m = 3;
    build_batch(data, obs, pre, &off, seed, ranges);
    CHECK(ranges.voxels == oracle);
  }
}

TEST_CASE("build_batch with sensor effects is a function of (seed, sample) only", "[trainer][augmentation]") {
  const auto data = test::synthetic_dataset(3, 5, 0);
  auto cfg = test::tiny_config();
  cfg.augmentation.jitter_sigma_m = 0.03;
  cfg.augmentation.resample_probability = 0.5;
  cfg.augmentation.scanline_probability = 0.5;
  cfg.augmentation.min_scanline_range_m = 20;
  cfg.augmentation.max_holes = 2;
  cfg.augmentation.ground_remnant_probability = 0.5;
  cfg.augmentation.visibility_probability = 0.5;
  const auto& pre = cfg.preprocessing;
  const std::size_t cells = pre.cells();
  std::vector<std::uint32_t> obs;
  for (std::uint32_t i = 0; i < data.observations.size(); ++i) obs.push_back(i);
  Batch a, b, plain;
  build_batch(data, obs, pre, &cfg.augmentation, 9, a);
  build_batch(data, obs, pre, &cfg.augmentation, 9, b);
  CHECK(a.voxels == b.voxels);
  CHECK(a.scales == b.scales);
  auto off = cfg.augmentation;
  off.jitter_sigma_m = off.resample_probability = off.scanline_probability = off.ground_remnant_probability = 0;
  off.visibility_probability = 0;
  off.max_holes = 0;
  build_batch(data, obs, pre, &off, 9, plain);
  CHECK(a.voxels != plain.voxels);
  // One sample built alone at its index equals the same sample in the whole batch.
  for (std::size_t i : {std::size_t{0}, std::size_t{4}, obs.size() - 1}) {
    Batch one;
    build_batch(data, {obs[i]}, pre, &cfg.augmentation, 9, one, i);
    CHECK(std::vector<float>(a.voxels.begin() + static_cast<std::ptrdiff_t>(i * cells),
                             a.voxels.begin() + static_cast<std::ptrdiff_t>((i + 1) * cells)) == one.voxels);
  }
  // The loader's threads do not change it.
  const auto plan = plan_epoch(data, labelled_observations(data, dataset::Split::kTrain), cfg, 1);
  std::vector<std::vector<float>> one, two;
  for (int threads : {1, 2}) {
    BatchLoader l(data, plan, pre, &cfg.augmentation, 42, threads, 2);
    Batch x;
    while (l.next(x)) (threads == 1 ? one : two).push_back(x.voxels);
  }
  CHECK(one == two);
}

TEST_CASE("the sensor-effect keys are documented, range-checked and typo-checked", "[trainer][augmentation]") {
  const std::string yaml = app::to_yaml(TrainConfig{});
  for (const char* key : {"jitter_sigma_m: 0.0", "resample_probability: 0.0", "max_resample_voxel_m: 0.3",
                          "scanline_probability: 0.0", "min_scanline_spacing_deg: 0.33", "max_scanline_spacing_deg: 0.5",
                          "min_scanline_range_m: 5.0", "max_scanline_range_m: 40.0", "max_holes: 0",
                          "max_hole_radius_m: 0.5", "ground_remnant_probability: 0.0", "visibility_probability: 0.0",
                          "min_view_range_m: 5.0", "max_view_range_m: 30.0"})
    CHECK_THAT(yaml, Contains(std::string("\n  ") + key + "\n"));
  CHECK_THAT(yaml, Contains("Range [0.0, 0.2]"));
  const auto load = [](const std::string& set) { return app::load_config<TrainConfig>("", {set}); };
  CHECK(load("augmentation.scanline_probability=0.25").augmentation.scanline_probability == 0.25);
  CHECK_THROWS_WITH(load("augmentation.jitter_sigma=0.01"),
                    Contains("unknown config key") && Contains("did you mean 'augmentation.jitter_sigma_m'"));
  CHECK_THROWS_WITH(load("augmentation.max_hole=2"), Contains("did you mean 'augmentation.max_holes'"));
  for (const char* bad : {"jitter_sigma_m=0.5", "jitter_sigma_m=-0.01", "resample_probability=1.5",
                          "max_resample_voxel_m=0.05", "max_resample_voxel_m=2", "scanline_probability=-1",
                          "min_scanline_spacing_deg=0.01", "max_scanline_spacing_deg=20", "min_scanline_range_m=0.5",
                          "max_scanline_range_m=500", "max_holes=-1", "max_holes=17", "max_hole_radius_m=0.05",
                          "ground_remnant_probability=2", "visibility_probability=1.5", "min_view_range_m=0.5",
                          "max_view_range_m=300"}) {
    INFO(bad);
    CHECK_THROWS_WITH(load(std::string("augmentation.") + bad),
                      Contains("'augmentation." + std::string(bad).substr(0, std::string(bad).find('='))) &&
                          Contains("out of range"));
  }
  CHECK_THROWS_AS(load("augmentation.max_holes=1.5"), ConfigError);
  // min <= max is checked with the rest of the training config.
  auto cfg = test::tiny_config();
  check_train_config(cfg);
  cfg.augmentation.min_scanline_spacing_deg = 1;
  CHECK_THROWS_WITH(check_train_config(cfg), Contains("augmentation.min_scanline_spacing_deg"));
  cfg = test::tiny_config();
  cfg.augmentation.min_scanline_range_m = 50;
  CHECK_THROWS_WITH(check_train_config(cfg), Contains("augmentation.max_scanline_range_m"));
  cfg = test::tiny_config();
  cfg.augmentation.min_view_range_m = 40;
  CHECK_THROWS_WITH(check_train_config(cfg), Contains("augmentation.max_view_range_m"));
}
