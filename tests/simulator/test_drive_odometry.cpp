// Routes, paths and drives through the street grid; the drifting odometry's statistics.

#include <cmath>

#include <catch2/catch.hpp>

#include "segmap/common/error.hpp"
#include "segmap/sim/drive.hpp"
#include "segmap/sim/odometry.hpp"
#include "segmap/sim/random.hpp"

using namespace segmap;
using namespace segmap::sim;

namespace {

StreetGrid grid(int nx, int ny, double spacing) {
  StreetGrid g;
  for (int i = 0; i <= nx; ++i) g.xs.push_back(i * spacing);
  for (int j = 0; j <= ny; ++j) g.ys.push_back(j * spacing * 1.1);
  return g;
}

// A long smooth drive: 1 m steps, heading a random walk, gentle hills.
PoseList long_drive(std::size_t n) {
  PoseList p;
  Rng rng(5);
  double heading = 0, x = 0, y = 0;
  for (std::size_t k = 0; k < n; ++k) {
    heading += rng.normal(0, 0.02);
    x += std::cos(heading);
    y += std::sin(heading);
    Pose T = Pose::Identity();
    T.rotate(Eigen::AngleAxisd(heading, Eigen::Vector3d::UnitZ()));
    T.translation() = Eigen::Vector3d(x, y, 2 * std::sin(k * 1e-3) + 1.73);
    p.push_back(T);
  }
  return p;
}

}  // namespace

TEST_CASE("simulator: legs never U-turn and reach their goal", "[simulator][drive]") {
  const auto g = grid(4, 3, 80);
  // Arriving at (2,1) heading +x, going to (1,1) behind us: must go around a block.
  const auto leg = plan_leg(g, Node(2, 1), 0, Node(1, 1), -1);
  REQUIRE(!leg.empty());
  CHECK(leg.back() == Node(1, 1));
  CHECK(leg.size() >= 3u);
  Node prev(2, 1);
  int dir = 0;
  for (const Node& n : leg) {
    CHECK((n - prev).cwiseAbs().sum() == 1);
    const int d = direction(prev, n);
    CHECK(d != (dir + 2) % 4);
    dir = d;
    prev = n;
  }
}

TEST_CASE("simulator: waypoints parse and reject bad input", "[simulator][drive]") {
  const auto g = grid(2, 2, 80);
  CHECK(parse_waypoints("0,0 1,0  2,2", g).size() == 3u);
  CHECK_THROWS_AS(parse_waypoints("0,0 3,0", g), ConfigError);
  CHECK_THROWS_AS(parse_waypoints("0,0 1;0", g), ConfigError);
  CHECK_THROWS_AS(parse_waypoints("0,0", g), ConfigError);
}

TEST_CASE("simulator: a path through a route is continuous with smooth heading", "[simulator][drive]") {
  const auto g = grid(3, 3, 80);
  DriveConfig cfg;
  cfg.length_m = 2500;
  const auto route = plan_route(g, cfg, 9);
  const Path p = Path::through(g, route, 1.75, 9.0);
  REQUIRE(p.length() > 2500);
  Eigen::Vector2d prev = p.position(0);
  double prev_h = p.heading(0);
  for (double s = 0.25; s < p.length(); s += 0.25) {
    const Eigen::Vector2d q = p.position(s);
    CHECK((q - prev).norm() == Approx(0.25).margin(1e-4));
    double dh = std::remainder(p.heading(s) - prev_h, 2 * M_PI);
    CHECK(std::abs(dh) <= 0.25 / 9.0 + 1e-9);  // curvature at most 1 / radius
    // Tangent agrees with the direction of motion.
    const Eigen::Vector2d t(std::cos(p.heading(s)), std::sin(p.heading(s)));
    CHECK((q - prev).normalized().dot(t) > 0.999);
    prev = q;
    prev_h = p.heading(s);
  }
}

TEST_CASE("simulator: the drift model's relative errors match the configured rates", "[simulator][odometry]") {
  const PoseList truth = long_drive(100000);  // 100 km
  for (auto [t, r] : {std::pair{1.0, 0.005}, std::pair{2.0, 0.02}}) {
    OdometryConfig cfg;
    cfg.translation_pct = t;
    cfg.rotation_deg_per_m = r;
    const PoseList odo = drift_odometry(truth, cfg, 17);
    REQUIRE(odo.size() == truth.size());
    CHECK((odo.front().matrix() - truth.front().matrix()).norm() < 1e-12);
    const DriftStats s = relative_drift(truth, odo, cfg.segment_m);
    INFO("configured " << t << " % and " << r << " deg/m, measured " << s.translation_pct << " % and "
                       << s.rotation_deg_per_m << " deg/m over " << s.segments << " segments");
    CHECK(s.segments > 5000u);
    CHECK(s.translation_pct == Approx(t).epsilon(0.2));
    CHECK(s.rotation_deg_per_m == Approx(r).epsilon(0.2));
    // It drifts: the end is far off the truth, as a real odometry's would be.
    CHECK((odo.back().translation() - truth.back().translation()).norm() > 50.0);
  }
  // Zero rates: the odometry is the truth.
  OdometryConfig zero;
  zero.translation_pct = 0;
  zero.rotation_deg_per_m = 0;
  const PoseList same = drift_odometry(truth, zero, 17);
  CHECK((same.back().translation() - truth.back().translation()).norm() < 1e-6);
  const DriftStats s0 = relative_drift(truth, same, 100);
  CHECK(s0.translation_pct < 1e-6);
}

#include <map>

#include "segmap/sim/traffic.hpp"

TEST_CASE("simulator: parked cars change between visits, never in sight", "[simulator][traffic]") {
  WorldConfig wc;
  wc.blocks_x = 3;
  wc.blocks_y = 3;
  World w = generate_world(wc, 3);
  DriveConfig dc;
  dc.length_m = 2500;
  SensorConfig sc;
  const Drive d = plan_drive(w, dc, sc, 4);
  TrafficConfig tc;
  tc.moving_cars = 4;
  const Traffic t(w, tc, d, sc.max_range_m, 4);
  REQUIRE(t.num_epochs() > 5u);
  CHECK(t.num_changes() > 0u);
  auto cars = [&](std::size_t e) {
    Mesh m;
    std::vector<ObjectInfo> objs;
    t.parked_cars(e, m, objs);
    std::map<std::uint16_t, Eigen::Vector3f> c;
    for (const auto& o : objs) c[o.instance] = o.bounds.center();
    return c;
  };
  std::size_t changed = 0;
  auto prev = cars(0);
  CHECK(prev.size() == w.parking.size());
  for (std::size_t e = 1; e < t.num_epochs(); ++e) {
    const auto cur = cars(e);
    // The ego's position when epoch e starts.
    const double te = e * tc.change_period_s;
    std::size_t f = 0;
    while (f + 1 < d.times.size() && d.times[f] < te) ++f;
    const Eigen::Vector2f ego = d.poses[f].translation().head<2>().cast<float>();
    // Cars that left (in prev only) or arrived (in cur only) were out of range.
    const auto out_of_sight = [&](const std::map<std::uint16_t, Eigen::Vector3f>& a,
                                  const std::map<std::uint16_t, Eigen::Vector3f>& b) {
      for (const auto& [id, c] : a) {
        if (b.count(id)) continue;
        ++changed;
        const Eigen::Vector2f xy = c.head(2);
        CHECK((xy - ego).norm() > sc.max_range_m);
      }
    };
    out_of_sight(prev, cur);
    out_of_sight(cur, prev);
    prev = cur;
  }
  CHECK(changed > 0u);
  // Moving cars drive: the same car is somewhere else a second later.
  Mesh m0, m1;
  std::vector<ObjectInfo> o0, o1;
  const Eigen::Vector3d far(-1e4, -1e4, 0);
  t.moving_cars(10.0, far, 1e6, m0, o0);
  t.moving_cars(11.0, far, 1e6, m1, o1);
  REQUIRE(o0.size() == 4u);
  REQUIRE(o1.size() == 4u);
  for (std::size_t i = 0; i < 4; ++i) {
    CHECK(o0[i].instance == o1[i].instance);
    CHECK(o0[i].semantic == 252);
    const double moved = (o0[i].bounds.center() - o1[i].bounds.center()).norm();
    CHECK(moved > 5.0);
    CHECK(moved < 13.0);
  }
}
