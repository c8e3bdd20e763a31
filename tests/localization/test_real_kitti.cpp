// Real KITTI data (SEGMAP_KITTI_FIXTURES): scans 720 and 1500 of sequence 08 were taken about
// 3 m apart driving in opposite directions. Segmented one each, the second is localized
// against the first and their ground-truth relative pose is recovered.
#include <cstdio>

#include <catch2/catch.hpp>

#include "segmap/io/kitti.hpp"
#include "segmap/localization/localizer.hpp"
#include "segmap/localization/scan_context.hpp"
#include "test_support.hpp"

using namespace segmap;
using namespace segmap::localization;

namespace {
void print_pose_error(const char* what, const Pose& est, const Pose& truth) {
  const Eigen::AngleAxisd aa((truth.inverse() * est).rotation());
  std::printf("%s: translation error %.3f m, rotation error %.3f deg\n", what,
              (truth.inverse() * est).translation().norm(), aa.angle() * 180 / M_PI);
}
}  // namespace

TEST_CASE("KITTI 08 reverse revisit: scan 1500 is localized against scan 720", "[localization][kitti]") {
  const auto root = test::kitti_fixtures("KITTI 08 reverse revisit");
  if (!root) return;
  const auto seq = io::KittiSequence::open(*root, "08");
  const Pose T720 = seq.pose_velo(720), T1500 = seq.pose_velo(1500);
  const Pose truth = T720.inverse() * T1500;  // scan 1500 in the frame of scan 720
  REQUIRE(truth.translation().norm() > 2.0);

  auto describer = description::make_eigen_describer();
  LocalizerConfig lc;
  segmentation::SegmentationPipelineConfig sc;

  // Map: scan 720 in its own sensor frame.
  recognition::SegmentMap map(describer->dim());
  Localizer mapper(lc, sc, *describer, 0);
  const io::Scan a = seq.read_scan(720, false);
  mapper.process(a.points, {}, Pose::Identity(), 0.0, 720);
  mapper.flush();
  for (auto& d : mapper.take_completed()) map.insert(std::move(d.segment), d.descriptor);
  REQUIRE(map.size() >= 10);

  // Query: scan 1500 in its own sensor frame; T_map_local is then scan 1500's pose in scan 720's frame.
  Localizer query(lc, sc, *describer, 1);
  const io::Scan b = seq.read_scan(1500, false);
  query.process(b.points, {}, Pose::Identity(), 100.0, 1500);
  query.wait_for_descriptions();  // a one-shot query: this scan's own descriptors
  const LocalizationResult r = query.localize(map, 100.0, false);
  if (r.accepted) print_pose_error("KITTI 08 720 <- 1500 (eigen, centroids)", r.T_map_local, truth);
  INFO("map segments " << map.size() << ", local segments " << r.local_segments << ", clique " << r.clique_size);
  REQUIRE(r.accepted);
  // Seen from opposite sides, segments are partial and their centroids shift, so the centroid
  // fit alone is coarse; ICP on the matched segments' points then recovers the pose.
  CHECK((truth.inverse() * r.T_map_local).translation().norm() < 2.0);

  LocalizerConfig icp_cfg = lc;
  icp_cfg.icp.enabled = true;
  recognition::SegmentMapConfig mc;
  mc.keep_points = true;
  recognition::SegmentMap map_pts(describer->dim(), mc);
  Localizer mapper2(icp_cfg, sc, *describer, 0, true);
  mapper2.process(a.points, {}, Pose::Identity(), 0.0, 720);
  mapper2.flush();
  for (auto& d : mapper2.take_completed()) map_pts.insert(std::move(d.segment), d.descriptor);
  Localizer query2(icp_cfg, sc, *describer, 1, true);
  query2.process(b.points, {}, Pose::Identity(), 100.0, 1500);
  query2.wait_for_descriptions();
  const LocalizationResult ri = query2.localize(map_pts, 100.0, false);
  REQUIRE(ri.accepted);
  CHECK(ri.icp_refined);
  print_pose_error("KITTI 08 720 <- 1500 (eigen, centroids + ICP)", ri.T_map_local, truth);
  CHECK((truth.inverse() * ri.T_map_local).translation().norm() < 1.5);
  CHECK(Eigen::AngleAxisd((truth.inverse() * ri.T_map_local).rotation()).angle() < 2.0 * M_PI / 180);

  // KITTI's ground truth is GPS/INS: between passes minutes apart it is off here, and ICP of
  // the two raw scans started from the ground truth converges away from it; that alignment is
  // the reference the segment-based estimate must match closely.
  {  // Reference: ICP of the raw scans (ground removed crudely by height) from the ground truth.
    std::vector<Eigen::Vector3f> pa, pb;
    for (const auto& p : a.points)
      if (p.z > -1.3f && std::hypot(p.x, p.y) < 40.f) pa.push_back(p.xyz());
    for (const auto& p : b.points)
      if (p.z > -1.3f && std::hypot(p.x, p.y) < 40.f) pb.push_back(p.xyz());
    recognition::IcpConfig ic;
    ic.max_iterations = 50;
    ic.max_correspondence_m = 0.5;
    const auto raw = recognition::icp_point_to_point(pb, pa, truth, ic);
    print_pose_error("KITTI 08 raw-scan ICP from ground truth vs ground truth", raw.T, truth);
    print_pose_error("KITTI 08 segments vs raw-scan ICP", ri.T_map_local, raw.T);
    CHECK(raw.converged);
    CHECK((raw.T.inverse() * ri.T_map_local).translation().norm() < 0.3);
    CHECK(Eigen::AngleAxisd((raw.T.inverse() * ri.T_map_local).rotation()).angle() < 1.0 * M_PI / 180);
  }
  // The Scan Context baseline finds the place (and the ~150 deg turn) but not the 3 m offset.
  ScanContextDatabase db;
  db.add(a.points, Pose::Identity());
  const ScanContextMatch m = db.query(make_scan_context(b.points, db.config()));
  print_pose_error("KITTI 08 720 <- 1500 (scan context)", db.estimated_pose(m), truth);
}
