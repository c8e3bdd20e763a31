#include <cmath>
#include <limits>
#include <random>

#include <catch2/catch.hpp>

#include "segmap/evaluation/reconstruction_quality.hpp"
#include "segmap/evaluation/roc.hpp"

using namespace segmap::evaluation;

TEST_CASE("AUC is 1 for separable distances, 0.5 for identical ones, and counts ties half", "[evaluation]") {
  CHECK(auc_from_distances({0.1, 0.2, 0.3}, {0.5, 0.9, 4.0}) == 1.0);
  CHECK(auc_from_distances({0.5, 0.9}, {0.1, 0.2}) == 0.0);
  CHECK(auc_from_distances({1, 1, 1}, {1, 1}) == 0.5);
  // Hand count: pos {1, 3}, neg {2, 3, 4}: 1 < all three (3), 3 vs {2: 0, 3: 0.5, 4: 1} = 1.5 -> 4.5 / 6.
  CHECK(auc_from_distances({1, 3}, {2, 3, 4}) == Approx(0.75));
  CHECK_THROWS(auc_from_distances({}, {1}));
}

TEST_CASE("AUC matches a brute-force pair count on random scores, and the curve ends at (1, 1)", "[evaluation]") {
  std::mt19937 rng(3);
  std::normal_distribution<double> g(0, 1);
  std::vector<double> pos(300), neg(700);
  for (auto& x : pos) x = std::round(g(rng) * 4) / 4;  // coarse values: many ties
  for (auto& x : neg) x = std::round((g(rng) + 1.0) * 4) / 4;
  double count = 0;
  for (double p : pos)
    for (double n : neg) count += p < n ? 1.0 : p == n ? 0.5 : 0.0;
  const auto curve = roc_from_distances(pos, neg, 50);
  CHECK(curve.auc == Approx(count / (300.0 * 700.0)).epsilon(1e-12));
  CHECK(curve.points.front().true_positive_rate == 0.0);
  CHECK(curve.points.back().true_positive_rate == 1.0);
  CHECK(curve.points.back().false_positive_rate == 1.0);
  for (std::size_t i = 1; i < curve.points.size(); ++i) {
    CHECK(curve.points[i].true_positive_rate >= curve.points[i - 1].true_positive_rate);
    CHECK(curve.points[i].false_positive_rate >= curve.points[i - 1].false_positive_rate);
  }
}

TEST_CASE("the reconstruction ratio is 1 for a cloud against itself and falls with noise", "[evaluation]") {
  std::mt19937 rng(4);
  std::uniform_real_distribution<float> u(0, 3);
  std::vector<Eigen::Vector3f> cloud(2000);
  for (auto& p : cloud) p = Eigen::Vector3f(u(rng), u(rng), u(rng) * 0.3f);
  CHECK(reconstruction_ratio(cloud, cloud, 0.1) == 1.0);
  double previous = 1.0;
  for (float sigma : {0.05f, 0.1f, 0.3f}) {
    std::normal_distribution<float> g(0, sigma);
    auto noisy = cloud;
    for (auto& p : noisy) p += Eigen::Vector3f(g(rng), g(rng), g(rng));
    const double r = reconstruction_ratio(cloud, noisy, 0.1);
    INFO("sigma " << sigma << ": ratio " << r);
    CHECK(r < previous);
    previous = r;
  }
  CHECK(previous < 0.5);
  CHECK(fraction_with_counterpart({}, cloud, 0.1) == 0.0);
  // Brute force on a small set.
  std::vector<Eigen::Vector3f> a(cloud.begin(), cloud.begin() + 200), b(cloud.begin() + 200, cloud.begin() + 400);
  std::size_t hits = 0;
  for (const auto& p : a) {
    bool any = false;
    for (const auto& q : b) any |= (p - q).norm() <= 0.25f;
    hits += any;
  }
  CHECK(fraction_with_counterpart(a, b, 0.25) == Approx(double(hits) / 200.0));
}

TEST_CASE("AUC by group equals the AUC of each group's positives alone, by brute force", "[evaluation]") {
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0, 1);
  std::uniform_int_distribution<std::size_t> pick(0, 3);
  std::vector<double> pos(400), neg(500);
  std::vector<std::size_t> group(pos.size());
  for (std::size_t i = 0; i < pos.size(); ++i) {
    group[i] = pick(rng) == 3 ? 2 : pick(rng) % 2;  // groups 0, 1, 2; group 3 stays empty
    pos[i] = std::round((g(rng) + 0.5 * double(group[i])) * 4) / 4;  // ties, and a different AUC per group
  }
  for (auto& x : neg) x = std::round((g(rng) + 1.0) * 4) / 4;
  const auto by = auc_by_group(pos, group, 4, neg);
  REQUIRE(by.size() == 4);
  std::size_t total = 0;
  for (std::size_t k = 0; k < 3; ++k) {
    double count = 0;
    std::size_t n = 0;
    for (std::size_t i = 0; i < pos.size(); ++i) {
      if (group[i] != k) continue;
      ++n;
      for (double x : neg) count += pos[i] < x ? 1.0 : pos[i] == x ? 0.5 : 0.0;
    }
    CHECK(by[k].count == n);
    CHECK(by[k].auc == Approx(count / (double(n) * double(neg.size()))).epsilon(1e-12));
    total += n;
  }
  CHECK(total == pos.size());
  CHECK(by[0].auc > by[2].auc);  // the shifted group is separated worse
  CHECK(by[3].count == 0);
  CHECK(std::isnan(by[3].auc));
  CHECK_THROWS(auc_by_group(pos, std::vector<std::size_t>(pos.size(), 4), 4, neg));  // group out of range
  CHECK_THROWS(auc_by_group(pos, group, 4, {}));
}

TEST_CASE("a non-finite distance is an error, never a score", "[evaluation]") {
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  CHECK_THROWS_WITH(auc_from_distances({0.1, nan}, {1.0, 2.0}), Catch::Matchers::Contains("non-finite"));
  CHECK_THROWS_WITH(auc_from_distances({0.1}, {inf, 2.0}), Catch::Matchers::Contains("non-finite"));
  CHECK_THROWS(roc_from_distances({nan}, {1.0}));
  CHECK_THROWS(auc_by_group({0.1, nan}, {0, 0}, 1, {1.0}));
}
