// Eigenvalue features (Weinmann 2014) against values computed by hand.

#include <cmath>
#include <random>

#include <Eigen/Geometry>
#include <catch2/catch.hpp>

#include "segmap/common/error.hpp"
#include "segmap/description/eigenvalue_features.hpp"

using namespace segmap;
using namespace segmap::description;


namespace {
std::vector<Eigen::Vector3f> transformed(std::vector<Eigen::Vector3f> pts) {
  // An arbitrary rotation and a large offset: the features must not care.
  const Eigen::Matrix3f R =
      (Eigen::AngleAxisf(0.7f, Eigen::Vector3f(1, 2, 3).normalized())).toRotationMatrix();
  for (auto& p : pts) p = R * p + Eigen::Vector3f(30.f, -20.f, 5.f);
  return pts;
}
}  // namespace

TEST_CASE("eigenvalue features of a line", "[description][eigen]") {
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i < 50; ++i) pts.emplace_back(0.1f * i, 0.f, 0.f);
  const auto f = eigenvalue_features(transformed(pts));
  // e = (1, 0, 0)
  CHECK(f.linearity == Approx(1.0).margin(1e-5));
  CHECK(f.planarity == Approx(0.0).margin(1e-5));
  CHECK(f.scattering == Approx(0.0).margin(1e-5));
  CHECK(f.omnivariance == Approx(0.0).margin(1e-3));
  CHECK(f.anisotropy == Approx(1.0).margin(1e-5));
  CHECK(f.eigenentropy == Approx(0.0).margin(1e-4));
  CHECK(f.change_of_curvature == Approx(0.0).margin(1e-5));
}

TEST_CASE("eigenvalue features of a square plane", "[description][eigen]") {
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i < 20; ++i)
    for (int j = 0; j < 20; ++j) pts.emplace_back(0.1f * i, 0.1f * j, 0.f);
  const auto f = eigenvalue_features(transformed(pts));
  // e = (1/2, 1/2, 0)
  CHECK(f.linearity == Approx(0.0).margin(1e-5));
  CHECK(f.planarity == Approx(1.0).margin(1e-5));
  CHECK(f.scattering == Approx(0.0).margin(1e-5));
  CHECK(f.omnivariance == Approx(0.0).margin(1e-3));
  CHECK(f.anisotropy == Approx(1.0).margin(1e-5));
  CHECK(f.eigenentropy == Approx(std::log(2.0)).margin(1e-4));
  CHECK(f.change_of_curvature == Approx(0.0).margin(1e-5));
}

TEST_CASE("eigenvalue features of an isotropic blob", "[description][eigen]") {
  // The 8 corners of a cube: covariance 0.25 * I.
  std::vector<Eigen::Vector3f> pts;
  for (int c = 0; c < 8; ++c) pts.emplace_back(c & 1 ? 1.f : 0.f, c & 2 ? 1.f : 0.f, c & 4 ? 1.f : 0.f);
  const auto f = eigenvalue_features(transformed(pts));
  // e = (1/3, 1/3, 1/3)
  CHECK(f.linearity == Approx(0.0).margin(1e-5));
  CHECK(f.planarity == Approx(0.0).margin(1e-5));
  CHECK(f.scattering == Approx(1.0).margin(1e-5));
  CHECK(f.omnivariance == Approx(1.0 / 3.0).margin(1e-5));
  CHECK(f.anisotropy == Approx(0.0).margin(1e-5));
  CHECK(f.eigenentropy == Approx(std::log(3.0)).margin(1e-5));
  CHECK(f.change_of_curvature == Approx(1.0 / 3.0).margin(1e-5));
}

TEST_CASE("eigenvalue features with three distinct eigenvalues use descending order", "[description][eigen]") {
  // +-3 on x, +-2 on y, +-1 on z (given in scrambled order): variances 9/3, 4/3, 1/3, so
  // e = (9, 4, 1) / 14.
  std::vector<Eigen::Vector3f> pts{{0, 0, 1}, {0, 2, 0}, {-3, 0, 0}, {0, 0, -1}, {3, 0, 0}, {0, -2, 0}};
  const auto f = eigenvalue_features(transformed(pts));
  const double e1 = 9.0 / 14, e2 = 4.0 / 14, e3 = 1.0 / 14;
  CHECK(f.normalized_eigenvalues(0) == Approx(e1).margin(1e-5));
  CHECK(f.normalized_eigenvalues(2) == Approx(e3).margin(1e-5));
  CHECK(f.linearity == Approx(5.0 / 9.0).margin(1e-5));
  CHECK(f.planarity == Approx(3.0 / 9.0).margin(1e-5));
  CHECK(f.scattering == Approx(1.0 / 9.0).margin(1e-5));
  CHECK(f.omnivariance == Approx(std::cbrt(36.0 / 2744.0)).margin(1e-5));
  CHECK(f.anisotropy == Approx(8.0 / 9.0).margin(1e-5));
  // -(9 ln(9/14) + 4 ln(4/14) + ln(1/14)) / 14, not the precedence-broken variant
  CHECK(f.eigenentropy == Approx(-(e1 * std::log(e1) + e2 * std::log(e2) + e3 * std::log(e3))).margin(1e-5));
  CHECK(f.eigenentropy == Approx(0.83047).margin(1e-4));
  CHECK(f.change_of_curvature == Approx(1.0 / 14.0).margin(1e-5));
}

TEST_CASE("eigenvalue descriptor layout and vertical extent", "[description][eigen]") {
  std::vector<Eigen::Vector3f> pts{{0, 0, 0}, {1, 0, 0.5f}, {0, 1, 2.0f}, {1, 1, -0.5f}};
  CHECK(eigenvalue_descriptor(pts).size() == 7);
  EigenvalueFeatureConfig cfg;
  cfg.vertical_extent = true;
  const auto d = eigenvalue_descriptor(pts, cfg);
  REQUIRE(d.size() == 8);
  CHECK(d[7] == Approx(2.5));
  CHECK_THROWS_AS(eigenvalue_features({{0, 0, 0}, {1, 1, 1}}), InputError);
  const auto z = eigenvalue_features({{1, 1, 1}, {1, 1, 1}, {1, 1, 1}});
  CHECK(z.linearity == 0.0);
  CHECK(z.eigenentropy == 0.0);
}
