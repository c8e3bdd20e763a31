// Realism parts of the simulator: foliage and fences that let beams through, the new kinds
// of objects with their labels, and the class-mix figures of segmap-scan-stats.

#include <cmath>
#include <map>
#include <set>

#include <catch2/catch.hpp>

#include "segmap/app/yaml_config.hpp"
#include "segmap/io/semantic_classes.hpp"
#include "segmap/segmentation/pipeline.hpp"
#include "segmap/sim/random.hpp"
#include "segmap/sim/ray_caster.hpp"
#include "segmap/sim/scan_stats.hpp"
#include "segmap/sim/simulator.hpp"
#include "segmap/sim/world.hpp"

using namespace segmap;
using namespace segmap::sim;

namespace {

SimConfig tiny(int azimuth_steps) {
  auto cfg = app::load_config<SimConfig>(SEGMAP_SOURCE_DIR "/configs/sim/tiny.yaml");
  cfg.sensor.azimuth_steps = azimuth_steps;
  return cfg;
}

}  // namespace

TEST_CASE("simulator: a crossing is passed with its transmission, the same every time", "[simulator][realism]") {
  const std::uint64_t key = 0x1234;
  for (float t : {0.0f, 0.2f, 0.63f, 1.0f}) {
    std::size_t passed = 0;
    const std::uint32_t n = 100000;
    for (std::uint32_t r = 0; r < n; ++r) {
      const bool p = passes_through(key, r, 1, t);
      CHECK(p == passes_through(key, r, 1, t));
      passed += p ? 1 : 0;
    }
    CHECK(static_cast<double>(passed) / n == Approx(t).margin(0.01));
  }
  // Crossings of one ray are decided independently: both of two crossings at 0.5 about a quarter.
  std::size_t both = 0;
  for (std::uint32_t r = 0; r < 100000; ++r) both += passes_through(key, r, 0, 0.5f) && passes_through(key, r, 1, 0.5f);
  CHECK(static_cast<double>(both) / 100000 == Approx(0.25).margin(0.01));
}

TEST_CASE("simulator: the share of beams a canopy returns follows its density", "[simulator][realism]") {
  CHECK(surface_transmission(0.9, 4) == Approx(std::pow(0.1, 0.25)).margin(1e-6));
  CHECK(surface_transmission(0.0, 4) == Approx(1.0f));
  CHECK(surface_transmission(1.0, 4) == Approx(0.0f));
  for (double density : {0.3, 0.6, 0.9}) {
    INFO("density " << density);
    World w;
    Rng rng(11);
    const std::uint32_t canopy = w.new_object(semantic_id::kVegetation, 0.6f);
    const Eigen::Vector3d centre(0, 0, 5);
    add_canopy(w, rng, centre, Eigen::Vector3d(2.5, 2.5, 2.0), density, canopy);
    // A wall behind it catches what passes.
    const std::uint32_t wall = w.new_object(semantic_id::kBuilding, 0.5f);
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = Eigen::Vector3d(15, 0, 5);
    w.mesh.add_box(T, Eigen::Vector3d(0.5, 20, 20), wall, w.objects);
    RayCaster rc;
    rc.set_layer(0, w.mesh);
    rc.commit();
    auto transmission = [&](const RayHit& h) { return w.objects[w.mesh.triangle_object[h.primitive]].transmission; };
    // Rays through the middle (within 0.3 m of the centre: both shells, four crossings).
    const Eigen::Vector3f o(-15, 0, 5);
    const std::size_t n = 20000;
    std::size_t from_canopy = 0, from_wall = 0;
    Rng jitter(3);
    for (std::size_t r = 0; r < n; ++r) {
      const Eigen::Vector3f target(0, static_cast<float>(jitter.uniform(-0.3, 0.3)), static_cast<float>(5 + jitter.uniform(-0.3, 0.3)));
      const Eigen::Vector3f d = (target - o).normalized();
      RayHit first;
      rc.cast(o, &d.x(), &d.y(), &d.z(), 1, 0.f, 100.f, &first);
      REQUIRE(first.t > 0);
      REQUIRE(w.mesh.triangle_object[first.primitive] == canopy);
      const RayHit last = trace_through(rc, o, d, 100.f, first, 77, static_cast<std::uint32_t>(r), transmission);
      REQUIRE(last.t > 0);
      const std::uint32_t obj = w.mesh.triangle_object[last.primitive];
      (obj == canopy ? from_canopy : from_wall) += 1;
      if (obj == wall) CHECK(last.t > 29.f);
    }
    CHECK(from_canopy + from_wall == n);
    CHECK(static_cast<double>(from_canopy) / n == Approx(density).margin(0.02));
  }
}

TEST_CASE("simulator: the town holds vegetation, clutter and fences, each with a label and its own instance",
          "[simulator][realism]") {
  const auto cfg = tiny(600);
  const World w = generate_world(cfg.world, static_cast<std::uint64_t>(cfg.seed));
  std::map<std::uint16_t, std::size_t> per_class;
  std::set<std::uint16_t> instances;
  std::size_t see_through_vegetation = 0, see_through_fences = 0, walls = 0;
  for (const auto& o : w.objects) {
    if (is_ground(o.semantic)) {
      CHECK(o.instance == 0);
      continue;
    }
    CHECK(o.semantic != 0);
    CHECK(o.instance != 0);
    CHECK(instances.insert(o.instance).second);  // unique
    ++per_class[o.semantic];
    CHECK(o.transmission >= 0.f);
    CHECK(o.transmission < 1.f);
    if (o.semantic == semantic_id::kVegetation && o.transmission > 0.f) ++see_through_vegetation;
    if (o.semantic == semantic_id::kFence) (o.transmission > 0.f ? see_through_fences : walls) += 1;
  }
  CHECK(per_class[semantic_id::kVegetation] > 50u);
  CHECK(per_class[semantic_id::kTrunk] > 20u);
  CHECK(per_class[semantic_id::kOtherObject] > 5u);  // bins, benches, bollards
  CHECK(per_class[semantic_id::kBicycle] > 0u);
  CHECK(per_class[semantic_id::kPole] > 5u);
  CHECK(per_class[semantic_id::kTrafficSign] > 0u);
  CHECK(see_through_vegetation == per_class[semantic_id::kVegetation]);
  CHECK(see_through_fences > 0u);
  CHECK(walls > 0u);
}

TEST_CASE("simulator: class shares and segments of a fixed seed's scans reproduce exactly", "[simulator][realism]") {
  const segmentation::SegmentationPipelineConfig seg;
  auto shares = [&] {
    Simulator sim(tiny(700), "00");
    std::vector<ScanStats> out;
    ScanData s;
    for (std::size_t k : {0u, 150u, 300u}) {
      sim.make_scan(k, s);
      io::Scan scan;
      scan.frame = k;
      scan.points = s.points;
      scan.labels = s.labels;
      out.push_back(scan_stats(scan, &seg));
    }
    return out;
  };
  const auto a = shares(), b = shares();
  REQUIRE(a.size() == b.size());
  std::size_t vegetation = 0, points = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    CHECK(a[i].class_points == b[i].class_points);
    CHECK(a[i].segments == b[i].segments);
    CHECK(a[i].segment_classes == b[i].segment_classes);
    std::size_t sum = 0;
    for (auto c : a[i].class_points) sum += c;
    CHECK(sum == a[i].points);
    CHECK(a[i].segments > 3u);
    vegetation += a[i].class_points[static_cast<std::size_t>(StatClass::kVegetation)];
    points += a[i].points;
  }
  // Vegetation is a real share of what the sensor sees (KITTI: about a quarter).
  CHECK(static_cast<double>(vegetation) / static_cast<double>(points) > 0.08);
}

TEST_CASE("simulator: scan statistics count classes and segments by majority label", "[simulator][realism]") {
  CHECK(stat_class_of(semantic_id::kRoad) == StatClass::kGround);
  CHECK(stat_class_of(semantic_id::kTerrain) == StatClass::kGround);
  CHECK(stat_class_of(semantic_id::kTrunk) == StatClass::kVegetation);
  CHECK(stat_class_of(semantic_id::kMovingCar) == StatClass::kVehicle);
  CHECK(stat_class_of(semantic_id::kBicycle) == StatClass::kVehicle);
  CHECK(stat_class_of(semantic_id::kTrafficSign) == StatClass::kPoleSign);
  CHECK(stat_class_of(semantic_id::kOtherObject) == StatClass::kOther);
  CHECK(stat_class_of(semantic_id::kUnlabeled) == StatClass::kUnlabelled);
  // A flat road, a wall (building) and a ball of foliage whose points are 80 % vegetation.
  io::Scan scan;
  auto add = [&](float x, float y, float z, std::uint16_t sem) {
    scan.points.push_back({x, y, z, 0.3f});
    scan.labels.push_back({sem, 0});
  };
  for (int i = -150; i <= 150; ++i)
    for (int j = -150; j <= 150; ++j) add(0.1f * static_cast<float>(i), 0.1f * static_cast<float>(j), -1.8f, semantic_id::kRoad);
  for (int j = -30; j <= 30; ++j)
    for (int h = 0; h <= 36; ++h) add(8.f, 0.1f * static_cast<float>(j), -1.6f + 0.1f * static_cast<float>(h), semantic_id::kBuilding);
  // One in five of the ball's points is labelled building: the majority decides.
  int k = 0;
  for (int i = 0; i < 126; ++i)
    for (int j = 1; j < 62; ++j, ++k) {
      const float a = 0.05f * static_cast<float>(i), b = 0.05f * static_cast<float>(j);
      add(4.f + 0.9f * std::sin(b) * std::cos(a), -6.f + 0.9f * std::sin(b) * std::sin(a), 0.3f + 0.9f * std::cos(b),
          k % 5 == 0 ? semantic_id::kBuilding : semantic_id::kVegetation);
    }
  const segmentation::SegmentationPipelineConfig seg;
  const ScanStats s = scan_stats(scan, &seg);
  CHECK(s.class_points[static_cast<std::size_t>(StatClass::kGround)] == 301u * 301u);
  REQUIRE(s.segmented);
  CHECK(s.segments == 2u);
  CHECK(s.segment_classes[static_cast<std::size_t>(StatClass::kBuilding)] == 1u);
  CHECK(s.segment_classes[static_cast<std::size_t>(StatClass::kVegetation)] == 1u);
}
