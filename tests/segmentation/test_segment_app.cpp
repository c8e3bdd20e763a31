// segmap-segment on a synthetic KITTI-format sequence and on the real fixture scans, and
// the segments of real cars.

#include <map>
#include <regex>

#include <catch2/catch.hpp>

#include "segmap/io/atomic_file.hpp"
#include "segmap/io/kitti.hpp"
#include "segmap/io/semantic_classes.hpp"
#include "segmap/segmentation/pipeline.hpp"
#include "synthetic_scene.hpp"
#include "test_support.hpp"

using namespace segmap;
using namespace segmap::segmentation;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

// A synthetic drive written in the KITTI layout (identity Tr: velodyne = cam0).
void write_synthetic_sequence(const fs::path& root, int scans) {
  const auto scene = test::road_scene(60, 9);
  test::LidarModel lidar;
  lidar.beams = 32;
  lidar.azimuths = 900;
  io::KittiWriter w(root, "00");
  io::Calibration calib;
  w.write_calibration(calib);
  PoseList poses;
  std::vector<double> times;
  for (int k = 0; k < scans; ++k) {
    const Pose T = test::sensor_pose(scene, 1.0 * k, 0, 0, lidar);
    const auto scan = test::simulate(scene, T, lidar);
    w.write_scan(static_cast<std::size_t>(k), scan.points);
    w.write_labels(static_cast<std::size_t>(k), scan.labels);
    poses.push_back(T);
    times.push_back(0.1 * k);
  }
  w.write_poses(poses);
  w.write_times(times);
}

}  // namespace

TEST_CASE("segmap-segment runs over a synthetic sequence and exports the segments", "[segmentation][app][e2e]") {
  test::TempDir dir("segmap-segment-app");
  write_synthetic_sequence(dir / "kitti", 6);
  const std::string cmd = test::app_path("segmap-segment") + " --kitti " + (dir / "kitti").string() +
                          " --sequence 00 --config " + SEGMAP_SOURCE_DIR + "/configs/segmentation/kitti.yaml" +
                          " --out " + (dir / "segments.ply").string() + " --scans-out " + (dir / "scans").string();
  const auto r = test::run_command(cmd);
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  const std::regex line(R"(scan 00000[0-5]: \d+ points, \d+ ground, .* (\d+) segments \(\d+ in all\).* ms)");
  int lines = 0;
  std::size_t last_segments = 0;
  for (std::sregex_iterator it(r.output.begin(), r.output.end(), line), end; it != end; ++it) {
    ++lines;
    last_segments = std::stoul((*it)[1]);
  }
  CHECK(lines == 6);
  CHECK(last_segments > 5);
  CHECK_THAT(r.output, Contains("time per scan [ms]: median"));
  const std::string ply = io::read_file(dir / "segments.ply");
  CHECK(ply.rfind("ply\nformat binary_little_endian 1.0\n", 0) == 0);
  CHECK(ply.size() > 1000);
  CHECK(fs::exists(dir / "scans" / "000005.ply"));

  SECTION("bad configuration is one clear error") {
    const auto bad = test::run_command(test::app_path("segmap-segment") + " --kitti " + (dir / "kitti").string() +
                                       " --set segmenter=watershed");
    CHECK(bad.exit_code == 1);
    CHECK_THAT(bad.output, Contains("segmenter"));
  }
}

TEST_CASE("segmap-segment with the indoor (smoothness) config", "[segmentation][app][e2e]") {
  test::TempDir dir("segmap-segment-indoor");
  write_synthetic_sequence(dir / "kitti", 3);
  const auto r = test::run_command(test::app_path("segmap-segment") + " --kitti " + (dir / "kitti").string() +
                                   " --config " + SEGMAP_SOURCE_DIR + "/configs/segmentation/indoor.yaml" +
                                   " --out " + (dir / "s.pcd").string());
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.output, Contains("wrote "));
  CHECK(fs::file_size(dir / "s.pcd") > 1000);
}

TEST_CASE("segmap-segment on the real KITTI fixture scans", "[segmentation][app][kitti][e2e]") {
  const auto root = test::kitti_fixtures("segmap-segment on KITTI");
  if (!root) return;
  test::TempDir dir("segmap-segment-kitti");
  const auto r = test::run_command(test::app_path("segmap-segment") + " --kitti " + root->string() +
                                   " --sequence 00 --config " + SEGMAP_SOURCE_DIR +
                                   "/configs/segmentation/kitti.yaml --out " + (dir / "segments.ply").string());
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.output, Contains("scan 000015:"));
  CHECK(fs::file_size(dir / "segments.ply") > 10000);
}

TEST_CASE("cars of KITTI 00 scan 0 are each mostly covered by one segment", "[segmentation][kitti]") {
  const auto root = test::kitti_fixtures("car segments on KITTI");
  if (!root) return;
  const auto seq = io::KittiSequence::open(*root, "00");
  const auto scan = seq.read_scan(0);
  REQUIRE(scan.labels.size() == scan.points.size());
  SegmentationPipelineConfig cfg;  // the defaults are the KITTI setting
  SegmentationPipeline pipe(cfg);
  const Pose T = seq.pose_velo(0);
  pipe.process(scan.points, scan.labels, T, seq.time(0), 0);

  // Per car instance: points, and how many of them sit in each segment.
  std::map<std::uint16_t, std::size_t> total;
  std::map<std::uint16_t, std::map<SegmentId, std::size_t>> per_segment;
  const auto& map = pipe.local_map();
  for (std::size_t i = 0; i < scan.points.size(); ++i) {
    const auto& l = scan.labels[i];
    if (l.semantic != semantic_id::kCar || l.instance == 0) continue;
    ++total[l.instance];
    const Eigen::Vector3f pw = (T * scan.points[i].xyz().cast<double>()).cast<float>();
    const auto v = map.find(map.key_of(pw));
    if (v == mapping::kNoVoxel || map.voxel(v).segment == mapping::kNoSegment) continue;
    ++per_segment[l.instance][map.voxel(v).segment];
  }
  int cars = 0, covered = 0;
  double sum_fraction = 0;
  for (const auto& [inst, n] : total) {
    if (n < 100) continue;
    ++cars;
    std::size_t best = 0;
    for (const auto& [sid, k] : per_segment[inst]) best = std::max(best, k);
    const double f = static_cast<double>(best) / static_cast<double>(n);
    sum_fraction += f;
    covered += f >= 0.5;
  }
  REQUIRE(cars >= 5);
  WARN("KITTI 00 scan 0: " << covered << " of " << cars
                           << " car instances (>= 100 points) have at least half of their points in one "
                              "segment; mean share in the best segment "
                           << sum_fraction / cars);
  CHECK(covered * 10 >= cars * 7);
}
