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

namespace {
// The oracles, written from the definition: bin (ring, sector) holds the largest z + height_offset_m of the
// points whose horizontal range r lies in [ring, ring + 1) * max_range / rings and whose azimuth in [0, 2 pi)
// lies in [sector, sector + 1) * 2 pi / sectors (0 when none); the distance is, minimised over the shifts s,
// the mean over the columns j non-empty in a and b of 1 - cos(a_j, b_{j+s}).
Eigen::MatrixXf direct_image(const PointCloud& points, const ScanContextConfig& c) {
  Eigen::MatrixXf img = Eigen::MatrixXf::Zero(c.rings, c.sectors);
  const double ring_m = c.max_range_m / c.rings, sector_rad = 2 * M_PI / c.sectors;
  for (int ring = 0; ring < c.rings; ++ring)
    for (int sector = 0; sector < c.sectors; ++sector)
      for (const PointXYZI& p : points) {
        const double r = std::sqrt(double(p.x) * p.x + double(p.y) * p.y);
        double a = std::atan2(double(p.y), double(p.x));
        if (a < 0) a += 2 * M_PI;
        if (r > 0 && r >= ring * ring_m && r < (ring + 1) * ring_m && a >= sector * sector_rad &&
            a < (sector + 1) * sector_rad)
          img(ring, sector) = std::max(img(ring, sector), float(p.z + c.height_offset_m));
      }
  return img;
}

double direct_distance(const Eigen::MatrixXf& a, const Eigen::MatrixXf& b, int& best_shift) {
  double best = 1.0;
  best_shift = 0;
  const int sectors = int(a.cols());
  for (int s = 0; s < sectors; ++s) {
    double sum = 0;
    int used = 0;
    for (int j = 0; j < sectors; ++j) {
      double dot = 0, na = 0, nb = 0;
      for (int r = 0; r < a.rows(); ++r) {
        dot += double(a(r, j)) * b(r, (j + s) % sectors);
        na += double(a(r, j)) * a(r, j);
        nb += double(b(r, (j + s) % sectors)) * b(r, (j + s) % sectors);
      }
      if (na == 0 || nb == 0) continue;
      sum += 1 - dot / std::sqrt(na * nb);
      ++used;
    }
    if (used && sum / used < best) {
      best = sum / used;
      best_shift = s;
    }
  }
  return best;
}
}  // namespace

TEST_CASE("Scan Context's image and distance equal direct implementations", "[localization][scancontext][oracle]") {
  ScanContextConfig c;
  c.rings = 10;
  c.sectors = 24;
  c.max_range_m = 70.0;
  const PointCloud a = place(3, yaw_pose(0.0, 0, 0)), b = place(3, yaw_pose(0.7, 2.0, -1.0)), other = place(9, yaw_pose(0, 0, 0));
  for (const PointCloud* cloud : {&a, &b, &other}) {
    const ScanContextDescriptor d = make_scan_context(*cloud, c);
    const Eigen::MatrixXf img = direct_image(*cloud, c);
    CHECK((d.image - img).cwiseAbs().maxCoeff() == 0.f);
    CHECK((d.ring_key - img.rowwise().mean()).cwiseAbs().maxCoeff() < 1e-5f);
    CHECK(img.maxCoeff() > 0.f);
  }
  const auto da = make_scan_context(a, c), db = make_scan_context(b, c), dother = make_scan_context(other, c);
  for (const auto& [x, y] : {std::pair{&da, &db}, {&db, &da}, {&da, &dother}, {&dother, &db}}) {
    int shift = -1, oracle_shift = -2;
    const double d = scan_context_distance(*x, *y, &shift);
    const double o = direct_distance(x->image, y->image, oracle_shift);
    CHECK(d == Approx(o).margin(1e-9));
    CHECK(shift == oracle_shift);
  }
  // A place and its copy turned by exactly 5 sectors: distance 0 at that shift.
  Pose turn = yaw_pose(-5 * 2 * M_PI / c.sectors, 0, 0);
  PointCloud turned;
  for (const auto& p : a) {
    const Eigen::Vector3d q = turn * Eigen::Vector3d(p.x, p.y, p.z);
    turned.push_back({float(q.x()), float(q.y()), float(q.z()), 0.f});
  }
  int shift = 0;
  CHECK(scan_context_distance(da, make_scan_context(turned, c), &shift) < 0.02);
  int oracle_shift = 0;
  direct_distance(da.image, make_scan_context(turned, c).image, oracle_shift);
  CHECK(shift == oracle_shift);
}
