// The whole pipeline on a synthetic town: segmentation -> eigenvalue descriptors ->
// retrieval -> verification -> localization, and loop closure with the pose graph.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>

#include <catch2/catch.hpp>

#include "segmap/localization/localizer.hpp"
#include "segmap/localization/segmap_system.hpp"
#include "synthetic_drive.hpp"

using namespace segmap;
using namespace segmap::localization;

namespace {
segmentation::SegmentationPipelineConfig seg_config() { return test::synthetic_town_segmentation(); }
double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}
}  // namespace

TEST_CASE("map-then-query: a reverse revisit 2 m apart is localized within 0.5 m (eigenvalue descriptor)",
          "[localization][end_to_end]") {
  const auto t_start = std::chrono::steady_clock::now();
  const test::SyntheticTown town(3, 0.2);
  auto describer = description::make_eigen_describer();
  LocalizerConfig lc;

  // Map: one lap with ground-truth poses.
  recognition::SegmentMap map(describer->dim());
  {
    Localizer mapper(lc, seg_config(), *describer);
    std::size_t f = 0;
    for (double s = 0; s < town.perimeter(); s += 2.0, ++f) {
      const Pose T = town.road_pose(s);
      mapper.process(town.scan(T), {}, T, 0.2 * double(f), f);
      for (auto& d : mapper.take_completed()) map.insert(std::move(d.segment), d.descriptor);
    }
    mapper.flush();
    for (auto& d : mapper.take_completed()) map.insert(std::move(d.segment), d.descriptor);
  }
  REQUIRE(map.size() > 50);

  // Queries: the opposite direction, 2 m to the side, in an odometry frame far from the map's.
  Pose T_odom_world = Pose::Identity();
  T_odom_world.linear() = Eigen::AngleAxisd(0.6, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T_odom_world.translation() = Eigen::Vector3d(40, -25, 3);
  Localizer query(lc, seg_config(), *describer, 1);
  std::vector<double> errors;
  std::size_t attempts = 0;
  std::size_t f = 1000;
  for (double s = 400; s > 250; s -= 2.5, ++f) {
    const Pose gt = town.road_pose(s, 2.0, /*reverse=*/true);
    const Pose od = T_odom_world * gt;
    query.process(town.scan(gt), {}, od, 0.2 * double(f), f);
    const LocalizationResult r = query.localize(map, 0.0, false);
    attempts += r.attempted ? 1 : 0;
    if (std::getenv("SEGMAP_TEST_DEBUG"))
      std::printf("s %.1f local %zu cand %zu edges %zu inliers %zu acc %d\n", s, r.local_segments, r.candidates, r.edges, r.clique_size, int(r.accepted));
    if (r.accepted) errors.push_back(((r.T_map_local * od).translation() - gt.translation()).norm());
  }
  const double recall = double(errors.size()) / double(std::max<std::size_t>(1, attempts));
  INFO("attempts " << attempts << " localized " << errors.size() << " median error " << median(errors) << " m");
  CHECK(recall > 0.5);
  CHECK(median(errors) < 0.5);
  CHECK(*std::max_element(errors.begin(), errors.end()) < 1.0);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  WARN("map-then-query end-to-end: " << secs << " s, recall " << recall << ", median error " << median(errors));
}

TEST_CASE("online loop closure: the pose graph reduces the end-point drift", "[localization][end_to_end]") {
  const test::SyntheticTown town(5, 0.2);
  auto describer = description::make_eigen_describer();
  LocalizerConfig lc;
  lc.time_filter_s = 20.0;
  recognition::SegmentMapConfig mc;
  mc.duplicate_time_window_s = lc.time_filter_s;
  SegMapSystemConfig sc;
  sc.mode = "online";
  sc.localizer = lc;
  sc.segmentation = seg_config();
  sc.map = mc;
  SegMapSystem system(sc, *describer);

  PoseList gt;
  for (double s = 0; s < 1.35 * town.perimeter(); s += 2.0) gt.push_back(town.road_pose(s));
  const PoseList od = test::drifting_odometry(gt, 0.01, 0.001, 17);
  std::size_t closures = 0;
  std::vector<double> closure_errors;
  double seg_ms = 0, desc_ms = 0, ret_ms = 0, ver_ms = 0, pg_ms = 0;
  for (std::size_t i = 0; i < gt.size(); ++i) {
    const PointCloud cloud = town.scan(gt[i]);
    const ScanReport rep = system.process({&cloud, nullptr, od[i], 0.2 * double(i), i, std::nullopt});
    seg_ms += rep.timings.segmentation_ms;
    desc_ms += rep.timings.description_ms;
    ret_ms += rep.timings.retrieval_ms;
    ver_ms += rep.timings.verification_ms;
    pg_ms += rep.pose_graph_ms;
    if (rep.closure.added) {
      ++closures;
      const Pose truth = gt[rep.closure.anchor_node].inverse() * gt[rep.node];
      closure_errors.push_back((truth.inverse() * rep.closure.T_anchor_node).translation().norm());
    }
  }
  system.finish();
  const PoseList est = system.poses();
  const double before = (od.back().translation() - gt.back().translation()).norm();
  const double after = (est.back().translation() - gt.back().translation()).norm();
  INFO("closures " << closures << " drift before " << before << " m, after " << after << " m, median closure error "
                   << median(closure_errors));
  REQUIRE(closures >= 3);
  CHECK(median(closure_errors) < 0.5);
  CHECK(after < 0.5 * before);
  WARN("loop closure: " << closures << " closures, end drift " << before << " -> " << after << " m; ms segmentation "
                         << seg_ms << " description " << desc_ms << " retrieval " << ret_ms << " verification "
                         << ver_ms << " pose graph " << pg_ms);
}
