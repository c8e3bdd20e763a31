// Ground removal on synthetic sloped/uneven scenes and on the real KITTI fixture scans.

#include <catch2/catch.hpp>

#include "segmap/io/kitti.hpp"
#include "segmap/segmentation/ground_removal.hpp"
#include "synthetic_scene.hpp"
#include "test_support.hpp"

using namespace segmap;
using namespace segmap::segmentation;

TEST_CASE("ground removal finds sloped and uneven ground but not the objects on it", "[segmentation][ground]") {
  const double slope = GENERATE(0.0, 0.08, 0.15);
  auto scene = test::road_scene(80, 5, slope, 0.4);
  test::LidarModel lidar;
  lidar.max_range = 50;  // the range of the ground grid (and of the local map)
  GroundRemovalConfig cfg;
  GroundScore total;
  for (double x : {0.0, 35.0}) {
    const Pose T = test::sensor_pose(scene, x, 0, 0.3, lidar);
    const auto scan = test::simulate(scene, T, lidar);
    const auto mask = detect_ground(scan.points, cfg);
    total += score_ground(mask, scan.labels);
  }
  WARN("synthetic ground, slope " << slope << ": precision " << total.precision() << ", recall "
                                  << total.recall());
  CHECK(total.precision() > 0.97);
  CHECK(total.recall() > 0.97);
}

TEST_CASE("a fixed height cut fails where the local planes do not", "[segmentation][ground]") {
  // The same scene on a 15 % slope: with a tiny slab and no slope allowance the method
  // degenerates and loses recall, which shows the test scene really is sloped.
  auto scene = test::road_scene(80, 5, 0.15, 0.0);
  test::LidarModel lidar;
  const Pose T = test::sensor_pose(scene, 10, 0, 0, lidar);
  const auto scan = test::simulate(scene, T, lidar);
  GroundRemovalConfig flat;
  flat.max_slope_deg = 0;
  flat.max_step_m = 0;
  flat.cell_size_m = 20;  // a few big level cells: close to a height cut
  const auto bad = score_ground(detect_ground(scan.points, flat), scan.labels);
  const auto good = score_ground(detect_ground(scan.points, GroundRemovalConfig{}), scan.labels);
  CHECK(good.recall() > 0.97);
  CHECK(bad.recall() < 0.8);
}

TEST_CASE("ground removal disabled marks nothing", "[segmentation][ground]") {
  GroundRemovalConfig cfg;
  cfg.enabled = false;
  PointCloud pc{{1, 1, -1.7f, 0}, {2, 2, -1.7f, 0}};
  CHECK(detect_ground(pc, cfg) == std::vector<std::uint8_t>{0, 0});
}

TEST_CASE("ground removal on the real KITTI scans against SemanticKITTI", "[segmentation][ground][kitti]") {
  const auto root = test::kitti_fixtures("ground removal on KITTI");
  if (!root) return;
  GroundRemovalConfig cfg;
  GroundScore total;
  struct Item {
    const char* seq;
    std::size_t frame;
  };
  for (const Item& it : {Item{"00", 0}, Item{"08", 720}, Item{"08", 1500}}) {
    const auto seq = io::KittiSequence::open(*root, it.seq);
    const auto scan = seq.read_scan(it.frame);
    REQUIRE(scan.labels.size() == scan.points.size());
    const auto s = score_ground(detect_ground(scan.points, cfg), scan.labels);
    WARN("KITTI " << it.seq << "/" << it.frame << ": ground precision " << s.precision() << ", recall "
                  << s.recall());
    // Most false positives are SemanticKITTI "vegetation" at ground level next to terrain.
    CHECK(s.precision() > 0.88);
    CHECK(s.recall() > 0.97);
    total += s;
  }
  WARN("KITTI fixtures overall: ground precision " << total.precision() << ", recall " << total.recall());
}
