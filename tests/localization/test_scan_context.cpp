// Scan Context: rotation handling and retrieval of a revisited place.
#include <filesystem>
#include <random>

#include <catch2/catch.hpp>

#include "segmap/io/atomic_file.hpp"
#include "segmap/localization/scan_context.hpp"

using namespace segmap;
using namespace segmap::localization;

namespace {
// A synthetic "place": boxes of random heights around the origin, sampled as points.
PointCloud place(unsigned seed, const Pose& T_place_sensor) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-60, 60), h(0.5f, 12.f);
  PointCloud world;
  for (int b = 0; b < 40; ++b) {
    const float cx = u(rng), cy = u(rng), top = h(rng);
    for (int k = 0; k < 200; ++k) {
      PointXYZI p;
      p.x = cx + (k % 10) * 0.3f;
      p.y = cy + (k / 10 % 5) * 0.3f;
      p.z = top * float(k) / 200.f - 1.7f;
      world.push_back(p);
    }
  }
  PointCloud out;
  const Pose inv = T_place_sensor.inverse();
  for (const auto& p : world) {
    const Eigen::Vector3d q = inv * Eigen::Vector3d(p.x, p.y, p.z);
    out.push_back({float(q.x()), float(q.y()), float(q.z()), 0.f});
  }
  return out;
}
Pose yaw_pose(double yaw, double x, double y) {
  Pose p = Pose::Identity();
  p.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  p.translation() = Eigen::Vector3d(x, y, 0);
  return p;
}
}  // namespace

TEST_CASE("scan context recognises a revisited place in the opposite direction", "[localization][scancontext]") {
  ScanContextConfig cfg;
  ScanContextDatabase db(cfg);
  for (unsigned s = 0; s < 30; ++s) db.add(place(s, Pose::Identity()), yaw_pose(0, 100.0 * s, 0));
  // Place 17 seen again, turned by 180 deg and offset by 0.5 m.
  const double yaw = M_PI;
  const auto q = make_scan_context(place(17, yaw_pose(yaw, 0.5, 0.0)), cfg);
  const ScanContextMatch m = db.query(q);
  REQUIRE(m.found);
  CHECK(m.map_index == 17);
  const double sector = 2 * M_PI / cfg.sectors;
  const double dyaw = std::remainder(m.yaw_rad - yaw, 2 * M_PI);
  CHECK(std::abs(dyaw) <= 1.5 * sector);
  const Pose est = db.estimated_pose(m);
  CHECK((est.translation() - Eigen::Vector3d(1700, 0, 0)).norm() < 1e-9);

  // A place never mapped is rejected (distance above the threshold) or at least not confident.
  const auto other = make_scan_context(place(999, Pose::Identity()), cfg);
  const ScanContextMatch mo = db.query(other);
  CHECK(mo.distance > m.distance);
}

TEST_CASE("a saved Scan Context database answers queries as the database it was saved from, placed",
          "[localization][scancontext]") {
  ScanContextConfig cfg;
  ScanContextDatabase db(cfg);
  for (unsigned s = 0; s < 12; ++s) db.add(place(s, Pose::Identity()), yaw_pose(0.1 * s, 50.0 * s, 3.0));
  const auto dir = std::filesystem::temp_directory_path() / "segmap_test_scancontext_db";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const auto file = dir / "map.scancontext";
  save_scan_context_database(file, db);

  // Loaded twice: once in place, once moved by a placement; then both halves of a "city".
  ScanContextDatabase city(cfg);
  append_scan_context_database(file, Pose::Identity(), city);
  const Pose placement = yaw_pose(0.7, 2000.0, -500.0);
  append_scan_context_database(file, placement, city);
  REQUIRE(city.size() == 2 * db.size());
  for (std::size_t i = 0; i < db.size(); ++i) {
    CHECK(city.descriptor(i).image == db.descriptor(i).image);
    CHECK(city.descriptor(i).ring_key == db.descriptor(i).ring_key);
    CHECK(city.pose(i).matrix() == db.pose(i).matrix());
    CHECK((city.pose(db.size() + i).matrix() - (placement * db.pose(i)).matrix()).norm() < 1e-9);
  }
  const auto q = make_scan_context(place(5, yaw_pose(0.2, 0.3, 0.0)), cfg);
  const ScanContextMatch a = db.query(q), b = city.query(q);
  REQUIRE(a.found);
  CHECK(b.distance == a.distance);
  CHECK(b.map_index % db.size() == a.map_index);

  const std::string bytes = io::read_file(file);
  auto write = [&](const std::string& s) {
    const auto p = dir / "bad.scancontext";
    io::write_file_atomic(p, s);
    return p;
  };
  auto fails_with = [&](const std::string& s, const std::string& what) {
    ScanContextDatabase d(cfg);
    const auto p = write(s);
    CHECK_THROWS_WITH(append_scan_context_database(p, Pose::Identity(), d),
                      Catch::Contains(p.string()) && Catch::Contains(what));
    CHECK(d.size() == 0);
  };
  fails_with("junk", "not a Scan Context database");
  fails_with(bytes.substr(0, 30), "truncated");
  fails_with(bytes.substr(0, bytes.size() - 100), "truncated");
  std::string flipped = bytes;
  flipped[200] ^= 0x10;
  fails_with(flipped, "checksum mismatch");
  ScanContextConfig other = cfg;
  other.sectors = 30;
  ScanContextDatabase d(other);
  CHECK_THROWS_WITH(append_scan_context_database(file, Pose::Identity(), d), Catch::Contains("sectors"));
  std::filesystem::remove_all(dir);
}
