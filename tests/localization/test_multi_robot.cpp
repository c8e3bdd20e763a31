// MultiRobotSystem on the synthetic town: two robots on the same road loop, robot 1 starting half
// a lap further on in an odometry frame of its own (its odometry starts at the identity, where
// robot 0's frame has robot 0's start), each with its own drift. The joint pose graph links them
// through inter-robot constraints and corrects both trajectories.
#include <cmath>
#include <numeric>
#include <optional>
#include <tuple>

#include <catch2/catch.hpp>

#include "segmap/common/error.hpp"
#include "segmap/localization/map_file.hpp"
#include "segmap/localization/multi_robot_system.hpp"
#include "synthetic_drive.hpp"
#include "test_support.hpp"

using namespace segmap;
using namespace segmap::localization;

namespace {

struct TwoRobots {
  test::SyntheticTown town{5, 0.2};
  PoseList gt[2], od[2];
  /// `exact`: odometry equal to the truth (robot 1's still in its own frame).
  explicit TwoRobots(bool exact, double laps = 1.1) {
    for (int r = 0; r < 2; ++r) {
      const double s0 = r == 0 ? 0.0 : 0.5 * town.perimeter();
      for (double s = 0; s < laps * town.perimeter(); s += 2.0) gt[r].push_back(town.road_pose(s0 + s));
    }
    od[0] = exact ? gt[0] : test::drifting_odometry(gt[0], 0.01, 0.001, 17);
    od[1] = exact ? gt[1] : test::drifting_odometry(gt[1], -0.008, -0.0012, 29);
    const Pose rebase = od[1].front().inverse();  // robot 1's frame: its start is the identity
    for (Pose& p : od[1]) p = rebase * p;
  }
  static double time(std::size_t i) { return 0.2 * double(i); }
};

SegMapSystemConfig config() {
  SegMapSystemConfig c;
  c.mode = "online";
  c.segmentation = test::synthetic_town_segmentation();
  c.localizer.time_filter_s = 20.0;
  c.map.duplicate_time_window_s = 20.0;
  return c;
}

struct Run {
  PoseList poses[2];
  std::vector<RobotClosure> closures;
  bool linked = false;
  std::size_t candidates = 0;
};

Run run(const TwoRobots& d, description::SegmentDescriber& describer, const InterRobotConfig& inter = {}) {
  MultiRobotSystem sys(config(), inter, 2, describer);
  Run out;
  const std::size_t n = std::max(d.gt[0].size(), d.gt[1].size());
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t r = 0; r < 2; ++r) {
      if (i >= d.gt[r].size()) continue;
      const PointCloud cloud = d.town.scan(d.gt[r][i]);
      const RobotScanReport rep = sys.process(r, {&cloud, nullptr, d.od[r][i], TwoRobots::time(i), i, d.gt[r][i]});
      out.candidates += rep.inter_candidates;
    }
  sys.finish();
  for (std::size_t r = 0; r < 2; ++r) out.poses[r] = sys.poses(r);
  out.closures = sys.closures();
  out.linked = sys.linked(1);
  return out;
}

double mean_error(const PoseList& truth, const PoseList& est, const Pose& align) {
  double s = 0;
  for (std::size_t i = 0; i < truth.size(); ++i) s += (truth[i].translation() - (align * est[i]).translation()).norm();
  return s / double(truth.size());
}

}  // namespace

TEST_CASE("multi-robot: two robots on the town, both corrected by the joint graph", "[localization][multi_robot]") {
  const TwoRobots d(false);
  auto describer = description::make_eigen_describer();
  const Run a = run(d, *describer);

  std::size_t intra = 0, inter = 0;
  double worst = 0;
  for (const RobotClosure& c : a.closures) {
    (c.kind == ClosureKind::kInter ? inter : intra) += 1;
    REQUIRE(c.has_error);
    worst = std::max(worst, c.error_m);
  }
  INFO("closures: " << intra << " intra, " << inter << " inter, worst " << worst << " m; candidates " << a.candidates);
  REQUIRE(a.linked);
  CHECK(inter >= 1);
  CHECK(worst < 3.0);  // no accepted constraint more than 3 m wrong

  // Robot 0's frame aligned to the truth at its start; both robots' estimates in that frame. The
  // odometry of each robot is aligned at its own true start (which the graph is not given for robot 1).
  const Pose align = d.gt[0].front() * a.poses[0].front().inverse();
  for (std::size_t r = 0; r < 2; ++r) {
    const double e_od = mean_error(d.gt[r], d.od[r], d.gt[r].front() * d.od[r].front().inverse());
    const double e_pg = mean_error(d.gt[r], a.poses[r], align);
    const double end_od = (d.gt[r].back().translation() -
                           (d.gt[r].front() * d.od[r].front().inverse() * d.od[r].back()).translation()).norm();
    const double end_pg = (d.gt[r].back().translation() - (align * a.poses[r].back()).translation()).norm();
    INFO("robot " << r << ": mean position error odometry " << e_od << " m, joint graph " << e_pg
                  << " m; end point " << end_od << " -> " << end_pg << " m");
    CHECK(e_pg < e_od);
    WARN("multi-robot, robot " << r << ": mean position error " << e_od << " -> " << e_pg << " m, end point " << end_od
                               << " -> " << end_pg << " m (" << intra << " intra, " << inter << " inter closures)");
  }

  // Same input, same output.
  const Run b = run(d, *describer);
  REQUIRE(b.closures.size() == a.closures.size());
  for (std::size_t k = 0; k < a.closures.size(); ++k) {
    CHECK(b.closures[k].node_a == a.closures[k].node_a);
    CHECK(b.closures[k].node_b == a.closures[k].node_b);
    CHECK((b.closures[k].T_ab.matrix() - a.closures[k].T_ab.matrix()).cwiseAbs().maxCoeff() == 0.0);
  }
  for (std::size_t r = 0; r < 2; ++r)
    for (std::size_t i = 0; i < a.poses[r].size(); ++i)
      CHECK((b.poses[r][i].matrix() - a.poses[r][i].matrix()).cwiseAbs().maxCoeff() == 0.0);
}

TEST_CASE("multi-robot: with exact odometry the joint solution is the truth", "[localization][multi_robot]") {
  const TwoRobots d(true, 0.8);
  auto describer = description::make_eigen_describer();
  const Run a = run(d, *describer);
  REQUIRE(a.linked);
  const Pose align = d.gt[0].front() * a.poses[0].front().inverse();
  double worst = 0;
  for (std::size_t r = 0; r < 2; ++r)
    for (std::size_t i = 0; i < d.gt[r].size(); ++i)
      worst = std::max(worst, (d.gt[r][i].translation() - (align * a.poses[r][i]).translation()).norm());
  INFO(a.closures.size() << " closures; worst position error of either robot " << worst << " m");
  CHECK(worst < 0.2);  // what remains is the closures' own centroid-alignment error
}

TEST_CASE("multi-robot gauge: a robot not linked yet keeps its own frame while the other's closures are solved",
          "[localization][multi_robot]") {
  // Robot 0 drives a street and comes back on it the other way (intra-robot closures, solved);
  // robot 1 drives a stretch far away (no association between them can be true). Robot 1 stays
  // unlinked and anchored at its first odometry pose: its estimate is its odometry.
  const test::SyntheticTown town(5, 0.2);
  PoseList gt0, gt1;
  for (double s = 0; s <= 80; s += 2.0) gt0.push_back(town.road_pose(s));
  for (double s = 80; s >= 0; s -= 2.0) gt0.push_back(town.road_pose(s, 2.0, /*reverse=*/true));
  for (double s = 265; s < 305; s += 2.0) gt1.push_back(town.road_pose(s));
  const PoseList od0 = test::drifting_odometry(gt0, 0.01, 0.001, 5);
  PoseList od1 = test::drifting_odometry(gt1, 0.01, -0.001, 6);
  const Pose rebase = od1.front().inverse();
  for (Pose& p : od1) p = rebase * p;
  SegMapSystemConfig c = config();
  c.localizer.time_filter_s = 4.0;
  c.map.duplicate_time_window_s = 4.0;
  auto describer = description::make_eigen_describer();
  MultiRobotSystem sys(c, {}, 2, *describer);
  std::size_t optimized = 0;
  for (std::size_t i = 0; i < gt0.size(); ++i) {
    const PointCloud cloud = town.scan(gt0[i]);
    optimized += sys.process(0, {&cloud, nullptr, od0[i], 0.2 * double(i), i, gt0[i]}).optimized ? 1 : 0;
    if (i < gt1.size()) {
      const PointCloud c1 = town.scan(gt1[i]);
      optimized += sys.process(1, {&c1, nullptr, od1[i], 0.2 * double(i), i, gt1[i]}).optimized ? 1 : 0;
    }
  }
  sys.finish();
  std::size_t intra = 0, inter = 0;
  for (const RobotClosure& cl : sys.closures()) (cl.kind == ClosureKind::kInter ? inter : intra) += 1;
  INFO(intra << " intra, " << inter << " inter closures, " << optimized << " optimisations");
  REQUIRE(intra >= 1);
  CHECK(inter == 0);
  CHECK(!sys.linked(1));
  const PoseList p1 = sys.poses(1);
  double worst = 0;
  for (std::size_t i = 0; i < p1.size(); ++i) worst = std::max(worst, (p1[i].matrix() - od1[i].matrix()).cwiseAbs().maxCoeff());
  CHECK(worst < 1e-9);
  // ... while robot 0's own closures did correct it.
  const PoseList p0 = sys.poses(0);
  CHECK((p0.back().translation() - gt0.back().translation()).norm() <
        (od0.back().translation() - gt0.back().translation()).norm());

  // The errors: robot 0 is the reference, aligned at its true start; robot 1, not linked, at its own.
  const auto errors = drive_position_errors(sys, {gt0, gt1});
  REQUIRE(errors.size() == 2);
  CHECK(errors[0].linked);
  CHECK_FALSE(errors[1].linked);
  for (const DrivePositionErrors& e : errors) {
    CHECK(e.joint_graph == e.joint_graph_at_own_start);
    CHECK(e.joint_graph.front() < 1e-9);
    CHECK(e.odometry.front() < 1e-9);
  }
  CHECK(errors[0].joint_graph.back() < errors[0].odometry.back());
  for (std::size_t i = 0; i < gt1.size(); ++i) CHECK(errors[1].joint_graph[i] == Approx(errors[1].odometry[i]).margin(1e-6));
  CHECK_THROWS_AS(drive_position_errors(sys, {gt0}), InputError);
  CHECK_THROWS_AS(drive_position_errors(sys, {gt0, gt0}), InputError);
}

TEST_CASE("multi-robot: misuse is a clear error", "[localization][multi_robot]") {
  auto describer = description::make_eigen_describer();
  SegMapSystemConfig c = config();
  c.mode = "map-query";
  CHECK_THROWS_WITH(MultiRobotSystem(c, {}, 2, *describer), Catch::Contains("mode must be online"));
  c = config();
  c.correct_map = true;
  CHECK_THROWS_WITH(MultiRobotSystem(c, {}, 2, *describer), Catch::Contains("correct_map"));
  InterRobotConfig bad;
  bad.confirmations = 0;
  CHECK_THROWS_AS(MultiRobotSystem(config(), bad, 2, *describer), ConfigError);
  MultiRobotSystem sys(config(), {}, 2, *describer);
  const PointCloud cloud = test::SyntheticTown(5, 0.2).scan(Pose::Identity());
  CHECK_THROWS_WITH(sys.process(2, {&cloud, nullptr, Pose::Identity(), 0.0, 0, std::nullopt}),
                    Catch::Contains("robot 2 does not exist"));
  Pose nan = Pose::Identity();
  nan.translation().x() = std::nan("");
  CHECK_THROWS_WITH(sys.process(1, {&cloud, nullptr, nan, 0.0, 4, std::nullopt}),
                    Catch::Contains("robot 1 frame 4 has a non-finite pose"));
  sys.process(1, {&cloud, nullptr, Pose::Identity(), 0.0, 4, std::nullopt});
  CHECK_THROWS_WITH(sys.process(1, {&cloud, nullptr, Pose::Identity(), 0.2, 4, std::nullopt}),
                    Catch::Contains("frame 4 was given twice"));
}

TEST_CASE("multi-robot with a prior map: a drive localizes against yesterday's map, in the map's frame",
          "[localization][multi_robot][map_file]") {
  // Day 1: robot 0's lap with its true poses (map-query, every scan a map scan) gives the map.
  // Day 2: robot 1's drive (half a lap further on, drifting odometry in its own frame) with that map
  // as the prior: it links to the map and its estimates come out in the map's (the truth's) frame.
  const TwoRobots d(false, 0.9);
  auto describer = description::make_eigen_describer();
  SegMapSystemConfig day1 = config();
  day1.mode = "map-query";
  day1.map_scans = 100000;
  SegMapSystem mapper(day1, *describer);
  for (std::size_t i = 0; i < d.gt[0].size(); ++i) {
    const PointCloud cloud = d.town.scan(d.gt[0][i]);
    mapper.process({&cloud, nullptr, d.gt[0][i], TwoRobots::time(i), i, d.gt[0][i]});
  }
  mapper.finish_map();
  REQUIRE(mapper.map().size() > 20);
  test::TempDir tmp("segmap-prior-map");
  save_map_file(tmp / "day1.map", mapper.map(), describer->signature(), d.gt[0]);
  const auto day1_map = [&] { return load_map_file(tmp / "day1.map").map; };

  const auto day2 = [&](std::optional<recognition::SegmentMap> prior) {
    MultiRobotSystem sys(config(), {}, 1, *describer, std::move(prior));
    const std::size_t me = sys.has_prior() ? 1 : 0;
    for (std::size_t i = 0; i < d.gt[1].size(); ++i) {
      const PointCloud cloud = d.town.scan(d.gt[1][i]);
      sys.process(me, {&cloud, nullptr, d.od[1][i], 1000.0 + TwoRobots::time(i), i, d.gt[1][i]});
    }
    sys.finish();
    return std::make_tuple(sys.poses(me), sys.closures(), sys.linked(me), sys.joint_map({}).size(),
                           sys.joint_scan_poses().size());
  };
  const auto [poses, closures, linked, joint_segments, joint_scans] = day2(day1_map());
  std::size_t against_map = 0;
  double worst = 0;
  for (const RobotClosure& c : closures) {
    if (c.kind == ClosureKind::kInter) {
      CHECK(c.robot_a == 0);
      CHECK(c.node_a == 0);  // the prior's one node
      ++against_map;
    }
    REQUIRE(c.has_error);
    worst = std::max(worst, c.error_m);
  }
  INFO(against_map << " constraints against the map of " << closures.size() << ", worst " << worst << " m");
  REQUIRE(linked);
  CHECK(against_map >= 2);
  CHECK(worst < 3.0);
  // No alignment: the map's frame is the truth's. The odometry is aligned at its own true start.
  const double e_map = mean_error(d.gt[1], poses, Pose::Identity());
  const double e_od = mean_error(d.gt[1], d.od[1], d.gt[1].front() * d.od[1].front().inverse());
  INFO("mean position error: odometry (aligned at its true start) " << e_od << " m, against the map " << e_map << " m");
  CHECK(e_map < e_od);
  CHECK(e_map < 1.0);
  WARN("prior map: mean position error " << e_od << " -> " << e_map << " m, " << against_map << " constraints");
  // The saved map would be the prior plus the drive's new segments, its scans the drive's.
  CHECK(joint_segments > mapper.map().size());
  CHECK(joint_scans == d.gt[1].size());

  // Without the prior the drive stays in its own odometry frame (far from the truth's).
  const auto [alone, alone_closures, alone_linked, s2, n2] = day2(std::nullopt);
  CHECK(mean_error(d.gt[1], alone, Pose::Identity()) > 5.0);

  // Misuse: the prior is not a drive; a prior of another descriptor size is refused.
  MultiRobotSystem sys(config(), {}, 1, *describer, day1_map());
  CHECK(sys.robots() == 2);
  const PointCloud cloud = d.town.scan(d.gt[1][0]);
  CHECK_THROWS_WITH(sys.process(0, {&cloud, nullptr, Pose::Identity(), 0.0, 0, std::nullopt}),
                    Catch::Contains("robot 0 is the prior map"));
  CHECK_THROWS_WITH(MultiRobotSystem(config(), {}, 1, *describer, recognition::SegmentMap(3)),
                    Catch::Contains("3-value descriptors"));
}
