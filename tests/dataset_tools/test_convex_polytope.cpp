// Exact convex-hull intersection and Jaccard index, against analytic values and Monte Carlo.

#include <random>

#include <Eigen/Geometry>
#include <catch2/catch.hpp>

#include "convex_polytope.hpp"

using namespace segmap::tools;
using V3 = Eigen::Vector3d;

namespace {
std::vector<V3> box_corners(const V3& lo, const V3& hi) {
  std::vector<V3> c;
  for (int i = 0; i < 8; ++i) c.emplace_back(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z());
  return c;
}

// Points on and in a randomly rotated ellipsoid.
std::vector<V3> random_blob(std::mt19937& rng, const V3& centre) {
  std::uniform_real_distribution<double> u(-1, 1), axis(0.5, 2.0);
  const Eigen::Matrix3d R = Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized().toRotationMatrix();
  const V3 radii(axis(rng), axis(rng), axis(rng));
  std::vector<V3> pts;
  std::normal_distribution<double> g;
  for (int i = 0; i < 200; ++i) {
    V3 d(g(rng), g(rng), g(rng));
    d = d.normalized() * std::cbrt(std::uniform_real_distribution<double>(0.2, 1)(rng));
    pts.push_back(centre + R * d.cwiseProduct(radii));
  }
  return pts;
}
}  // namespace

TEST_CASE("unit cube volume and two cubes offset by half a side have Jaccard 1/3", "[dataset_tools]") {
  const auto a = convex_hull(box_corners(V3(0, 0, 0), V3(1, 1, 1)));
  const auto b = convex_hull(box_corners(V3(0.5, 0, 0), V3(1.5, 1, 1)));
  CHECK(a.volume() == Approx(1.0).epsilon(1e-12));
  CHECK(a.intersection(b).volume() == Approx(0.5).epsilon(1e-12));
  CHECK(jaccard_index(a, b) == Approx(1.0 / 3.0).epsilon(1e-12));
  CHECK(jaccard_index(a, a) == Approx(1.0).epsilon(1e-12));
  const auto far = convex_hull(box_corners(V3(3, 0, 0), V3(4, 1, 1)));
  CHECK(jaccard_index(a, far) == 0.0);
  const auto touching = convex_hull(box_corners(V3(1, 0, 0), V3(2, 1, 1)));
  CHECK(jaccard_index(a, touching) == Approx(0.0).margin(1e-12));
  // A cube inside another: J = 1/8.
  const auto inner = convex_hull(box_corners(V3(0.25, 0.25, 0.25), V3(0.75, 0.75, 0.75)));
  CHECK(jaccard_index(a, inner) == Approx(0.125).epsilon(1e-12));
}

TEST_CASE("random convex shapes agree with a Monte Carlo estimate of the Jaccard index", "[dataset_tools]") {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> shift(-1.2, 1.2);
  int checked = 0;
  for (int trial = 0; trial < 6; ++trial) {
    const auto a = convex_hull(random_blob(rng, V3::Zero()));
    const auto b = convex_hull(random_blob(rng, V3(shift(rng), shift(rng), shift(rng))));
    REQUIRE_FALSE(a.empty());
    REQUIRE_FALSE(b.empty());
    const double exact = jaccard_index(a, b);
    // Monte Carlo over a box holding both, with the hulls' own half-space tests.
    std::uniform_real_distribution<double> u(-4.5, 4.5);
    std::size_t in_a = 0, in_b = 0, both = 0;
    for (int i = 0; i < 400000; ++i) {
      const V3 x(u(rng), u(rng), u(rng));
      const bool ia = a.contains(x), ib = b.contains(x);
      in_a += ia, in_b += ib, both += ia && ib;
    }
    const double mc = double(both) / double(in_a + in_b - both);
    INFO("trial " << trial << ": exact " << exact << ", Monte Carlo " << mc);
    CHECK(exact == Approx(mc).margin(0.01));
    CHECK(a.volume() == Approx(double(in_a) / 400000 * 729.0).epsilon(0.03));
    checked += exact > 0.05;
  }
  CHECK(checked >= 3);  // the offsets were small enough for real overlaps
}

TEST_CASE("flat, collinear and tiny segments have no volume and do not crash", "[dataset_tools]") {
  std::vector<V3> flat, line;
  for (int i = 0; i < 50; ++i) {
    flat.emplace_back(i % 7, i / 7, 0.0);
    line.emplace_back(i, 2 * i, 3 * i);
  }
  CHECK(convex_hull(flat).empty());
  CHECK(convex_hull(line).empty());
  CHECK(convex_hull({V3(0, 0, 0), V3(1, 0, 0), V3(0, 1, 0)}).empty());
  CHECK(convex_hull({}).empty());
  const auto cube = convex_hull(box_corners(V3(0, 0, 0), V3(1, 1, 1)));
  CHECK(jaccard_index(convex_hull(flat), cube) == 0.0);
  CHECK(jaccard_index(convex_hull(line), convex_hull(line)) == 0.0);
}
