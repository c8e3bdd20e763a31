// Umeyama, geometric verification and ICP on synthetic centroids and points.
#include <random>

#include <catch2/catch.hpp>

#include "segmap/recognition/geometric_verification.hpp"
#include "segmap/recognition/icp.hpp"
#include "segmap/recognition/rigid_transform.hpp"

using namespace segmap;
using namespace segmap::recognition;

namespace {
Pose random_pose(std::mt19937& rng, double max_t) {
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::Quaterniond q(u(rng), u(rng), u(rng), u(rng));
  q.normalize();
  Pose T = Pose::Identity();
  T.linear() = q.toRotationMatrix();
  T.translation() = max_t * Eigen::Vector3d(u(rng), u(rng), u(rng));
  return T;
}
double rot_err_deg(const Pose& a, const Pose& b) {
  const Eigen::AngleAxisd aa((a.inverse() * b).rotation());
  return aa.angle() * 180.0 / M_PI;
}
}  // namespace

TEST_CASE("Umeyama recovers a random rigid transform exactly without noise", "[recognition][umeyama]") {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-30, 30);
  for (int trial = 0; trial < 50; ++trial) {
    const Pose T = random_pose(rng, 100);
    Point3List src, dst;
    const int n = 3 + trial % 20;
    for (int i = 0; i < n; ++i) {
      src.emplace_back(u(rng), u(rng), u(rng) / 10);
      dst.push_back(T * src.back());
    }
    const Pose E = estimate_rigid_transform(src, dst);
    CHECK((E.matrix() - T.matrix()).cwiseAbs().maxCoeff() < 1e-8);
    CHECK(rms_residual(E, src, dst) < 1e-8);
  }
  CHECK_THROWS(estimate_rigid_transform(Point3List(2), Point3List(2)));
}

TEST_CASE("Umeyama stays within noise bounds", "[recognition][umeyama]") {
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-30, 30);
  std::normal_distribution<double> noise(0.0, 0.1);
  for (int trial = 0; trial < 50; ++trial) {
    const Pose T = random_pose(rng, 100);
    Point3List src, dst;
    for (int i = 0; i < 20; ++i) {
      src.emplace_back(u(rng), u(rng), u(rng) / 3);
      dst.push_back(T * src.back() + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
    }
    const Pose E = estimate_rigid_transform(src, dst);
    // 20 points spread over ~60 m with 0.1 m noise: centroid error ~0.04 m, rotation ~0.3 deg.
    CHECK((E.translation() - T.translation()).norm() < 0.5);
    CHECK(rot_err_deg(E, T) < 1.0);
    CHECK(rms_residual(E, src, dst) < 0.3);
  }
}

TEST_CASE("geometric verification finds the consistent correspondences among outliers", "[recognition][verification]") {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-40, 40);
  std::normal_distribution<double> jitter(0.0, 0.05);
  // Map of 300 segments; the local map sees 25 of them through T (map <- local), plus 15 others.
  Point3List map;
  for (int i = 0; i < 300; ++i) map.emplace_back(u(rng) * 5, u(rng) * 5, u(rng) / 20);
  const Pose T = random_pose(rng, 50);
  Point3List local;
  std::vector<std::uint32_t> truth;
  for (int i = 0; i < 25; ++i) {
    const auto m = static_cast<std::uint32_t>(i * 11);
    truth.push_back(m);
    local.push_back(T.inverse() * map[m] + Eigen::Vector3d(jitter(rng), jitter(rng), jitter(rng)));
  }
  for (int i = 0; i < 15; ++i) local.emplace_back(u(rng), u(rng), u(rng) / 20);
  std::vector<Candidate> cands;
  for (std::uint32_t l = 0; l < local.size(); ++l) {
    if (l < truth.size()) cands.push_back({l, truth[l], 0.1f});
    for (int k = 0; k < 20; ++k) cands.push_back({l, static_cast<std::uint32_t>(rng() % map.size()), 1.0f});
  }
  GeometricVerificationConfig cfg;
  const Verification v = verify_candidates(local, map, cands, cfg);
  REQUIRE(v.accepted);
  CHECK(v.clique_complete);
  CHECK(v.clique_nodes > 0);
  CHECK(v.inliers.size() >= 24);
  std::size_t correct = 0;
  for (const auto& c : v.inliers) correct += (c.local < truth.size() && truth[c.local] == c.map) ? 1 : 0;
  CHECK(correct + 1 >= v.inliers.size());
  CHECK((v.T_map_local.translation() - T.translation()).norm() < 0.2);
  CHECK(rot_err_deg(v.T_map_local, T) < 0.5);

  // Too few consistent candidates: no localization.
  std::vector<Candidate> few(cands.begin(), cands.begin() + 21 * 5);
  cfg.min_consistent = 7;
  CHECK_FALSE(verify_candidates(local, map, few, cfg).accepted);
  CHECK_THROWS(verify_candidates(local, map, {{999, 0, 0.f}}, cfg));
}

TEST_CASE("point-to-point ICP refines a perturbed alignment", "[recognition][icp]") {
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> u(0, 1);
  // Points on three orthogonal planes (a corner of a building): well constrained.
  std::vector<Eigen::Vector3f> target;
  for (int i = 0; i < 3000; ++i) {
    const float a = u(rng) * 10, b = u(rng) * 10;
    if (i % 3 == 0) target.emplace_back(a, b, 0.f);
    else if (i % 3 == 1) target.emplace_back(a, 0.f, b);
    else target.emplace_back(0.f, a, b);
  }
  Pose T = Pose::Identity();
  T.linear() = Eigen::AngleAxisd(0.05, Eigen::Vector3d(0.2, 0.3, 1).normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.3, -0.2, 0.15);
  std::vector<Eigen::Vector3f> source;
  for (std::size_t i = 0; i < target.size(); i += 2) source.push_back((T.inverse() * target[i].cast<double>()).cast<float>());
  IcpConfig cfg;
  cfg.enabled = true;
  cfg.max_iterations = 60;
  const IcpResult r = icp_point_to_point(source, target, Pose::Identity(), cfg);
  CHECK((r.T.translation() - T.translation()).norm() < 0.02);
  CHECK(rot_err_deg(r.T, T) < 0.2);
  CHECK(r.inliers > source.size() / 2);
}

TEST_CASE("geometric verification of a repetitive grid stops at the node budget with a consistent clique",
          "[recognition][verification]") {
  // A 7 x 7 grid of segments 10 m apart, every local segment a candidate for every map segment:
  // the grid's translations and symmetries make a dense consistency graph full of large cliques.
  Point3List map, local;
  for (int i = 0; i < 7; ++i)
    for (int j = 0; j < 7; ++j) map.emplace_back(10.0 * i, 10.0 * j, 0.0);
  Pose T = Pose::Identity();
  T.translate(Eigen::Vector3d(3, -4, 0.5));
  for (const auto& m : map) local.push_back(T.inverse() * m);
  std::vector<Candidate> cands;
  for (std::uint32_t l = 0; l < local.size(); ++l)
    for (std::uint32_t m = 0; m < map.size(); ++m) cands.push_back({l, m, 1.0f});
  GeometricVerificationConfig cfg;
  cfg.max_clique_nodes = 500;
  const Verification v = verify_candidates(local, map, cands, cfg);
  CHECK_FALSE(v.clique_complete);
  CHECK(v.clique_nodes == 500);
  REQUIRE(v.accepted);
  REQUIRE(v.inliers.size() >= static_cast<std::size_t>(cfg.min_consistent));
  // The inliers are pairwise consistent and one-to-one, whatever the budget cut.
  for (std::size_t a = 0; a < v.inliers.size(); ++a)
    for (std::size_t b = a + 1; b < v.inliers.size(); ++b) {
      const Candidate& x = v.inliers[a];
      const Candidate& y = v.inliers[b];
      REQUIRE(x.local != y.local);
      REQUIRE(x.map != y.map);
      const double dl = (local[x.local] - local[y.local]).norm(), dm = (map[x.map] - map[y.map]).norm();
      REQUIRE(std::abs(dl - dm) <= cfg.resolution_m + 1e-6);
    }
  // The same input gives the same inliers.
  const Verification w = verify_candidates(local, map, cands, cfg);
  REQUIRE(w.inliers.size() == v.inliers.size());
  for (std::size_t a = 0; a < v.inliers.size(); ++a) CHECK(w.inliers[a].map == v.inliers[a].map);
}
