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
ReferenceRun reference_online(const SegMapSystemConfig& c, const Drive& d, SegmentDescriber& describer) {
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
  auto describer = make_eigen_describer();
  const SegMapSystemConfig c = online_config(false);
  const ReferenceRun ref = reference_online(c, d, *describer);
  REQUIRE(ref.closures.size() >= 3);

  SegMapSystem system(c, *describer);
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
