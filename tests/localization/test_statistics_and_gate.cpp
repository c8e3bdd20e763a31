// The shared order statistics (segmap/common/statistics.hpp) against brute-force definitions, and
// the loop-closure measurement, spacing and gate that the single- and multi-robot systems share.

#include <random>

#include <catch2/catch.hpp>

#include "segmap/common/statistics.hpp"
#include "segmap/localization/loop_closer.hpp"

using namespace segmap;

TEST_CASE("order statistics: NaN when empty, and the documented ranks", "[localization][statistics]") {
  CHECK(std::isnan(median({})));
  CHECK(std::isnan(percentile_nearest_rank({}, 0.9)));
  CHECK(std::isnan(percentile_interpolated({}, 0.5)));
  CHECK(std::isnan(quantile_lower(std::vector<float>{}, 0.5)));
  CHECK(median({3, 1, 2}) == 2);
  CHECK(median({4, 1, 3, 2}) == 2.5);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-10, 10);
  for (int n : {1, 2, 7, 100}) {
    std::vector<double> v(static_cast<std::size_t>(n));
    for (auto& x : v) x = u(rng);
    std::vector<double> sorted = v;
    std::sort(sorted.begin(), sorted.end());
    for (double p : {0.0, 0.1, 0.5, 0.9, 1.0}) {
      INFO("n " << n << " p " << p);
      // Oracles: ranks counted out by hand on the sorted copy.
      const double pos = p * (n - 1);
      const auto lo = static_cast<std::size_t>(std::floor(pos)), hi = static_cast<std::size_t>(std::ceil(pos));
      CHECK(percentile_nearest_rank(v, p) == sorted[static_cast<std::size_t>(std::lround(pos))]);
      CHECK(percentile_interpolated(v, p) == Approx(sorted[lo] + (pos - double(lo)) * (sorted[hi] - sorted[lo])));
      CHECK(quantile_lower(v, p) == sorted[lo]);
    }
  }
}

TEST_CASE("the loop-closure gate: floor plus a fraction of the path, off at fraction 0", "[localization]") {
  localization::LoopCloserConfig cfg;
  cfg.max_correction_fraction = 0.05;
  cfg.max_correction_floor_m = 2.0;
  Pose current = Pose::Identity();
  current.translation() = Eigen::Vector3d(100, 0, 0);
  Pose closure = current;
  closure.translation().y() += 6.9;  // 6.9 m of correction: within 2 + 0.05 x 100 = 7 m
  CHECK(localization::closure_within_gate(cfg, current, closure, 100.0));
  closure.translation().y() += 0.2;  // 7.1 m
  CHECK_FALSE(localization::closure_within_gate(cfg, current, closure, 100.0));
  CHECK(localization::closure_within_gate(cfg, current, closure, 110.0));  // a longer path allows more
  cfg.max_correction_fraction = 0;
  closure.translation().y() += 1e4;
  CHECK(localization::closure_within_gate(cfg, current, closure, 1.0));
}

TEST_CASE("the loop-closure measurement is the scan's pose in its anchor, and closures keep their spacing",
          "[localization]") {
  // An anchor a and a scan b at known true poses; the drive's odometry frame is the truth moved by
  // D, the map's frame the truth moved by E, so the localization is T_map_local = E D^-1.
  const auto pose = [](double yaw, double x, double y) {
    Pose p = Pose::Identity();
    p.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    p.translation() = Eigen::Vector3d(x, y, 0.5);
    return p;
  };
  const Pose a = pose(0.3, 10, -4), b = pose(-1.1, 42, 7), D = pose(0.7, -3, 20), E = pose(-0.2, 100, 5);
  const Pose T_ab = localization::closure_measurement(E * a, E * D.inverse(), D * b);
  CHECK((T_ab.matrix() - (a.inverse() * b).matrix()).cwiseAbs().maxCoeff() < 1e-9);

  localization::LoopCloserConfig cfg;
  cfg.min_scans_between_closures = 5;
  localization::ClosureGap gap;
  CHECK(gap.allows(cfg, 0));  // no closure yet: any scan
  gap.closed_at(7);
  CHECK_FALSE(gap.allows(cfg, 11));
  CHECK(gap.allows(cfg, 12));
  cfg.min_scans_between_closures = 0;
  CHECK(gap.allows(cfg, 7));
}
