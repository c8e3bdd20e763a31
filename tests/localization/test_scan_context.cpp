// Scan Context: rotation handling and retrieval of a revisited place.
#include <random>

#include <catch2/catch.hpp>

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
