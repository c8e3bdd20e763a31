// SegMapSystem without any app: online without map correction equals the hand-written loop it
// replaced; with correction, every map segment sits at the corrected pose of its scan applied to
// its local centroid; map-query equals the hand-written map-then-query loop.
#include <cmath>
#include <map>
#include <optional>

#include <catch2/catch.hpp>

#include "segmap/common/error.hpp"
#include "segmap/localization/localizer.hpp"
#include "segmap/localization/pose_graph.hpp"
#include "segmap/localization/segmap_system.hpp"
#include "synthetic_drive.hpp"

using namespace segmap;
using namespace segmap::localization;

namespace {

struct Drive {
  test::SyntheticTown town{5, 0.2};
  PoseList gt, od;
  Drive(double laps, double step, double scale_error, double yaw_bias) {
    for (double s = 0; s < laps * town.perimeter(); s += step) gt.push_back(town.road_pose(s));
    od = test::drifting_odometry(gt, scale_error, yaw_bias, 17);
  }
  double time(std::size_t i) const { return 0.2 * double(i); }
};

SegMapSystemConfig online_config(bool correct_map) {
  SegMapSystemConfig c;
  c.mode = "online";
  c.correct_map = correct_map;
  c.segmentation = test::synthetic_town_segmentation();
  c.localizer.time_filter_s = 20.0;
  c.map.duplicate_time_window_s = 20.0;
  return c;
}

struct Closure {
  std::size_t node, anchor;
  Pose T;
};

// The online loop as segmap-localize and LoopCloser wrote it by hand before SegMapSystem (commit
// ad57f65): the slow obvious reference. Its map stays in the odometry frame.
struct ReferenceRun {
  std::vector<Closure> closures;
  std::size_t gated = 0;
  PoseList poses;
  std::size_t map_segments = 0;
};
ReferenceRun reference_online(const SegMapSystemConfig& c, const Drive& d, description::SegmentDescriber& describer) {
  ReferenceRun out;
  Localizer localizer(c.localizer, c.segmentation, describer, 0, c.map.keep_points);
  recognition::SegmentMap map(describer.dim(), c.map);
  PoseGraph graph(c.pose_graph);
  PoseList odometry;
  std::map<std::size_t, std::size_t> node_of_frame;
  std::size_t last_closure = 0, pending = 0;
  bool any = false;
  for (std::size_t i = 0; i < d.gt.size(); ++i) {
    const Pose& O = d.od[i];
    localizer.process(d.town.scan(d.gt[i]), {}, O, d.time(i), i);
    const std::size_t node = odometry.empty() ? graph.add_pose(O) : graph.add_pose_with_odometry(odometry.back().inverse() * O);
    odometry.push_back(O);
    node_of_frame[i] = node;
    for (auto& s : localizer.take_completed()) map.insert(std::move(s.segment), s.descriptor);
    const LocalizationResult r = localizer.localize(map, d.time(i), true);
    const bool gap_ok = !any || node >= last_closure + std::size_t(c.loop_closure.min_scans_between_closures);
    if (!r.accepted || !gap_ok) continue;
    const auto it = node_of_frame.find(std::size_t(r.map_anchor_frame));
    if (it == node_of_frame.end()) continue;
    const std::size_t a = it->second;
    const Pose T_ab = odometry[a].inverse() * r.T_map_local * O;
    double path = 0;
    for (std::size_t k = a + 1; k <= node; ++k) path += (odometry[k].translation() - odometry[k - 1].translation()).norm();
    const Pose current = graph.pose(a).inverse() * graph.pose(node);
    if ((current.translation() - T_ab.translation()).norm() >
        c.loop_closure.max_correction_floor_m + c.loop_closure.max_correction_fraction * path) {
      ++out.gated;
      continue;
    }
    graph.add_loop_closure(a, node, T_ab);
    out.closures.push_back({node, a, T_ab});
    any = true;
    last_closure = node;
    if (++pending >= std::size_t(c.loop_closure.optimize_every_n_closures)) {
      graph.optimize();
      pending = 0;
    }
  }
  if (pending > 0) graph.optimize();
  localizer.flush();
  for (auto& s : localizer.take_completed()) map.insert(std::move(s.segment), s.descriptor);
  out.poses = graph.poses();
  out.map_segments = map.size();
  return out;
}

double max_pose_difference(const Pose& a, const Pose& b) { return (a.matrix() - b.matrix()).cwiseAbs().maxCoeff(); }

}  // namespace

TEST_CASE("SegMapSystem online without map correction gives the hand-written loop's closures and trajectory",
          "[localization][system]") {
  const Drive d(1.35, 2.0, 0.01, 0.001);
  auto describer = description::make_eigen_describer();
  const SegMapSystemConfig c = online_config(false);
  const ReferenceRun ref = reference_online(c, d, *describer);
  REQUIRE(ref.closures.size() >= 3);

  SegMapSystem system(c, *describer);
  const PointCloud cloud0 = d.town.scan(d.gt[0]);
  {  // A non-finite pose is an error naming the frame, before anything changes ...
    Pose bad = Pose::Identity();
    bad.translation().x() = std::nan("");
    try {
      system.process({&cloud0, nullptr, bad, 0.0, 7, std::nullopt});
      FAIL("no error");
    } catch (const InputError& e) {
      CHECK(std::string(e.what()).find("frame 7 has a non-finite pose") != std::string::npos);
    }
  }
  // ... and leaves no trace: the drive below still gets nodes 0, 1, ... and the reference's results.
  std::vector<Closure> closures;
  std::size_t gated = 0;
  for (std::size_t i = 0; i < d.gt.size(); ++i) {
    const PointCloud cloud = d.town.scan(d.gt[i]);
    const ScanReport r = system.process({&cloud, nullptr, d.od[i], d.time(i), i, d.gt[i]});
    CHECK(r.node == i);
    CHECK(r.role == ScanRole::kOnline);
    if (r.closure.added) {
      closures.push_back({r.node, r.closure.anchor_node, r.closure.T_anchor_node});
      CHECK(r.anchor_frame == r.closure.anchor_node);
      REQUIRE(r.has_error);  // both true poses were given
      const Pose truth = d.gt[r.closure.anchor_node].inverse() * d.gt[i];
      CHECK(r.error_m == Approx((truth.inverse() * r.closure.T_anchor_node).translation().norm()));
    }
    gated += r.closure.gated ? 1 : 0;
    CHECK(r.segments_moved == 0);
  }
  system.finish();
  CHECK_THROWS_AS(system.process({&cloud0, nullptr, Pose::Identity(), 0.0, 99999, std::nullopt}), InputError);
  INFO("closures " << closures.size() << " (reference " << ref.closures.size() << "), gated " << gated);
  REQUIRE(closures.size() == ref.closures.size());
  CHECK(gated == ref.gated);
  for (std::size_t k = 0; k < closures.size(); ++k) {
    CHECK(closures[k].node == ref.closures[k].node);
    CHECK(closures[k].anchor == ref.closures[k].anchor);
    CHECK(max_pose_difference(closures[k].T, ref.closures[k].T) == 0.0);
  }
  const PoseList est = system.poses();
  REQUIRE(est.size() == ref.poses.size());
  double worst = 0;
  for (std::size_t i = 0; i < est.size(); ++i) worst = std::max(worst, max_pose_difference(est[i], ref.poses[i]));
  CHECK(worst == 0.0);  // same operations in the same order: bit for bit
  CHECK(system.map().size() == ref.map_segments);
}

// Each map segment is at its scan's corrected pose applied to its local centroid: at the end in
// either setting, and after every optimisation with correct_map (during_run).
static void check_map_correction(bool during_run) {
  // A drive with a planted drift (1 % scale error and 0.001 rad of yaw per 2 m step: some 28 m at
  // the end, odometry edges of KITTI quality or worse), so that the closures correct by metres.
  const Drive d(1.35, 2.0, 0.01, 0.001);
  auto describer = description::make_eigen_describer();
  const SegMapSystemConfig c = online_config(during_run);
  SegMapSystem system(c, *describer);
  // The oracle's own bookkeeping: the same Localizer on the same scans hands out the same completed
  // segments (it never sees the map), with their centroids in the odometry frame.
  Localizer oracle(c.localizer, c.segmentation, *describer, 0, false);
  struct Local {
    std::size_t frame;
    Eigen::Vector3d centroid_odom;
  };
  std::map<std::uint64_t, Local> seen;
  auto take = [&] {
    for (auto& s : oracle.take_completed()) seen[s.segment.id] = {std::size_t(s.segment.frame), s.segment.centroid};
  };
  // centroid = P_k * O_k^-1 * c_odom for every live map segment, P the graph's current estimate.
  auto check_map = [&](const char* when) {
    const PoseList P = system.poses();
    const recognition::SegmentMap& map = system.map();
    std::size_t checked = 0;
    double worst = 0, largest_correction = 0;
    for (std::uint32_t s = 0; s < map.slots(); ++s) {
      if (!map.alive(s)) continue;
      const auto& e = map.entry(s);
      const auto it = seen.find(e.id);
      REQUIRE(it != seen.end());
      REQUIRE(it->second.frame == e.frame);
      const std::size_t k = it->second.frame;  // frame i is node i here
      const Eigen::Vector3d local = d.od[k].inverse() * it->second.centroid_odom;
      worst = std::max(worst, (P[k] * local - e.centroid).norm());
      largest_correction = std::max(largest_correction, (P[k] * local - it->second.centroid_odom).norm());
      ++checked;
    }
    INFO(when << ": " << checked << " segments, worst " << worst << " m, largest correction " << largest_correction);
    CHECK(checked == map.size());
    CHECK(worst < 1e-4);  // the map holds centroids in float (sub-millimetre; each correction rounds again)
    return largest_correction;
  };
  std::size_t optimisations = 0, closures = 0;
  double largest = 0;
  for (std::size_t i = 0; i < d.gt.size(); ++i) {
    const PointCloud cloud = d.town.scan(d.gt[i]);
    oracle.process(cloud, {}, d.od[i], d.time(i), i);
    take();
    const ScanReport r = system.process({&cloud, nullptr, d.od[i], d.time(i), i, d.gt[i]});
    closures += r.closure.added ? 1 : 0;
    if (r.closure.optimized) {
      ++optimisations;
      if (during_run) {
        CHECK(r.segments_moved > 0);
        largest = std::max(largest, check_map("after an optimisation"));
      }
    }
    if (!during_run) CHECK(r.segments_moved == 0);
  }
  system.finish();
  oracle.flush();
  take();
  largest = std::max(largest, check_map("at the end"));
  REQUIRE(optimisations >= 3);
  CHECK(largest > 2.0);  // the corrections were real: metres, not round-off
  // The corrected map is nearer the truth than the odometry's: segment k's true place is
  // G_k * O_k^-1 * c_odom.
  double err_corrected = 0, err_odometry = 0;
  std::size_t n = 0;
  const recognition::SegmentMap& map = system.map();
  for (std::uint32_t s = 0; s < map.slots(); ++s) {
    if (!map.alive(s)) continue;
    const auto& l = seen.at(map.entry(s).id);
    const Eigen::Vector3d truth = d.gt[l.frame] * (d.od[l.frame].inverse() * l.centroid_odom);
    err_corrected += (map.entry(s).centroid - truth).norm();
    err_odometry += (l.centroid_odom - truth).norm();
    ++n;
  }
  double traj_od = 0, traj_pg = 0;
  const PoseList est = system.poses();
  for (std::size_t i = 0; i < est.size(); ++i) {
    traj_od += (d.od[i].translation() - d.gt[i].translation()).norm() / double(est.size());
    traj_pg += (est[i].translation() - d.gt[i].translation()).norm() / double(est.size());
  }
  INFO("mean map error: odometry " << err_odometry / n << " m, corrected " << err_corrected / n << " m; closures "
                                   << closures << "; mean trajectory error " << traj_od << " -> " << traj_pg);
  // The drive revisits only its first third, so the middle of the lap stays partly uncorrected:
  // the map follows the trajectory.
  CHECK(err_corrected < 0.7 * err_odometry);
  CHECK(err_corrected / double(n) < traj_pg + 1.5);
  const double before = (d.od.back().translation() - d.gt.back().translation()).norm();
  const double after = (system.poses().back().translation() - d.gt.back().translation()).norm();
  CHECK(after < 0.5 * before);
}

TEST_CASE("SegMapSystem map correction during the run (correct_map): every segment follows every optimisation",
          "[localization][system]") {
  check_map_correction(true);
}

TEST_CASE("SegMapSystem map correction at the end (default): the odometry-frame map moves once at finish()",
          "[localization][system]") {
  check_map_correction(false);
}

TEST_CASE("SegmentMap::transform_entries moves centroids, points and the centroid index", "[localization][system]") {
  recognition::SegmentMapConfig mc;
  mc.keep_points = true;
  recognition::SegmentMap map(2, mc);
  for (int i = 0; i < 20; ++i) {
    recognition::MapSegment s;
    s.id = std::uint64_t(i);
    s.centroid = Eigen::Vector3d(10.0 * i, 0, 0);
    s.frame = std::uint64_t(i % 2);
    s.num_points = 1;
    s.points = {Eigen::Vector3f(10.0f * float(i), 1.0f, 0.0f)};
    map.insert(s, Eigen::Vector2f(float(i), 0.0f));
  }
  Pose delta = Pose::Identity();
  delta.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  delta.translation() = Eigen::Vector3d(0, 0, 5);
  const std::size_t moved = map.transform_entries([&](const recognition::MapEntry& e, Pose& d) {
    if (e.frame != 1) return false;
    d = delta;
    return true;
  });
  CHECK(moved == 10);
  for (std::uint32_t s = 0; s < map.slots(); ++s) {
    const auto& e = map.entry(s);
    const Eigen::Vector3d orig(10.0 * double(e.id), 0, 0);
    const Eigen::Vector3d want = e.frame == 1 ? Eigen::Vector3d(0, 10.0 * double(e.id), 5) : orig;
    CHECK((e.centroid - want).norm() < 1e-5);  // the map holds centroids in float
    const Eigen::Vector3d p = map.points(s).at(0).cast<double>();
    const Eigen::Vector3d pwant = e.frame == 1 ? Eigen::Vector3d(-1, 10.0 * double(e.id), 5) : Eigen::Vector3d(orig.x(), 1, 0);
    CHECK((p - pwant).norm() < 1e-4);
    // The radius search finds each entry at its new place only.
    const auto at_new = map.within(want, 0.5);
    CHECK(at_new == std::vector<std::uint32_t>{s});
    if (e.frame == 1 && e.id != 0) CHECK(map.within(orig, 0.5).empty());
  }
  // A new segment near a moved one is a duplicate there (the index follows the move).
  recognition::MapSegment dup;
  dup.id = 100;
  dup.centroid = Eigen::Vector3d(0, 30, 5.5);  // near moved entry 3
  dup.num_points = 5;
  const auto res = map.insert(dup, Eigen::Vector2f(0, 0));
  CHECK(res.inserted);
  CHECK(res.replaced == 1);
}
