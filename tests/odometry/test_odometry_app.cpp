// segmap-odometry end to end on a KITTI folder written from the exactly ray-cast street.

#include <catch2/catch.hpp>

#include <fstream>

#include "analytic_world.hpp"
#include "segmap/common/pose_math.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/io/kitti.hpp"
#include "test_support.hpp"

using namespace segmap;
namespace fs = std::filesystem;

namespace {

/// A 25-scan drive at 8 m/s through the street as KITTI sequence 00 (Tr = identity), with ground truth.
PoseList write_street(const fs::path& root, bool empty_scan = false) {
  const test::AnalyticWorld world = test::AnalyticWorld::street(40, 3);
  io::KittiWriter w(root, "00");
  w.write_calibration({});
  PoseList gt;
  std::vector<double> times;
  Eigen::Matrix<double, 6, 1> v;
  v << 8, 0, 0, 0, 0, 0.05;
  for (std::size_t k = 0; k < 25; ++k) {
    Pose T = Pose::Identity();
    T.translation().z() = 1.8;
    T = T * se3_exp(v * (0.1 * double(k)));
    gt.push_back(T);
    PointCloud pts = test::spin(world, T, std::nullopt).points;
    if (empty_scan && k == 12) pts.clear();
    w.write_scan(k, pts);
    times.push_back(0.1 * double(k));
  }
  w.write_times(times);
  w.write_poses(gt);
  return gt;
}

}  // namespace

TEST_CASE("segmap-odometry writes a KITTI poses file, the devkit's errors and the failures", "[odometry][app][e2e]") {
  test::TempDir tmp("segmap-odometry-app");
  const PoseList gt = write_street(tmp / "kitti", true);
  const auto r = test::run_command(test::app_path("segmap-odometry") + " --kitti " + (tmp / "kitti").string() +
                                   " --sequence 00 --no-plots --out " + (tmp / "out").string());
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  const PoseList est = io::read_poses(tmp / "out/00.txt");
  REQUIRE(est.size() == gt.size());
  CHECK((est.back().translation() - gt.back().translation()).norm() < 0.3);
  const std::string summary = io::read_file(tmp / "out/summary.yaml");
  CHECK(summary.find("too_few_points: 1,") != std::string::npos);  // the empty scan, counted
  CHECK(r.output.find("1 scans with too few points") != std::string::npos);
  // 2.4 m of driving holds no 100 m devkit segment: no figure, not a zero.
  CHECK(summary.find("kitti_errors: {translation_percent: null") != std::string::npos);
  CHECK(summary.find("scans_per_s:") != std::string::npos);
  CHECK(fs::exists(tmp / "out/odometry.csv"));
  CHECK(fs::exists(tmp / "out/poses_ground_truth.txt"));
}

TEST_CASE("segmap-odometry: bad input is a clear error before any work", "[odometry][app][e2e]") {
  test::TempDir tmp("segmap-odometry-bad");
  write_street(tmp / "kitti");
  const std::string app = test::app_path("segmap-odometry") + " --kitti " + (tmp / "kitti").string() + " --no-plots";
  SECTION("times that do not increase") {
    test::write_text(tmp / "kitti/sequences/00/times.txt", [] {
      std::string t;
      for (int k = 0; k < 25; ++k) t += std::to_string(k == 10 ? 0.5 : 0.1 * k) + "\n";
      return t;
    }());
    const auto r = test::run_command(app + " --out " + (tmp / "out").string());
    CHECK(r.exit_code == 1);
    CHECK(r.output.find("times.txt") != std::string::npos);
    CHECK(r.output.find("times must increase") != std::string::npos);
    CHECK(!fs::exists(tmp / "out/00.txt"));
  }
  SECTION("an output path that is a file") {
    test::write_text(tmp / "file", "x");
    const auto r = test::run_command(app + " --out " + (tmp / "file").string());
    CHECK(r.exit_code == 2);  // a bad command line, refused when it is parsed
    CHECK(r.output.find("file: the output folder is a regular file, not a folder") != std::string::npos);
  }
  SECTION("a typo in a config key") {
    const auto r = test::run_command(app + " --set odometry.voxel_size=1 --out " + (tmp / "out").string());
    CHECK(r.exit_code == 1);
    CHECK(r.output.find("voxel_size_m") != std::string::npos);  // the suggestion
  }
}

TEST_CASE("segmap-localize --mode online runs the LiDAR odometry when the folder has no odometry file",
          "[odometry][app][e2e]") {
  test::TempDir tmp("segmap-localize-lidar");
  const PoseList gt = write_street(tmp / "kitti");
  const std::string app = test::app_path("segmap-localize") + " --kitti " + (tmp / "kitti").string() +
                          " --sequence 00 --no-plots --no-viewer --set export_map=false";
  SECTION("one drive: the default without an odometry file") {
    const auto r = test::run_command(app + " --mode online --out " + (tmp / "one").string());
    INFO(r.output);
    REQUIRE(r.exit_code == 0);
    const std::string summary = io::read_file(tmp / "one/summary.yaml");
    CHECK(summary.find("odometry_source: lidar\n") != std::string::npos);
    CHECK(summary.find("odometry: {scans: 25,") != std::string::npos);
    CHECK(io::read_file(tmp / "one/timings.csv").find("odometry_ms") != std::string::npos);
    // The odometry the system used is the front end's: close to the truth, not the truth itself.
    const PoseList od = io::read_poses(tmp / "one/poses_odometry.txt");
    REQUIRE(od.size() == gt.size());
    const double end = (od.back().translation() - gt.back().translation()).norm();
    CHECK(end < 0.3);
    CHECK(end > 0.0);
  }
  SECTION("a folder of scans, calibration and times only") {
    fs::remove(tmp / "kitti/poses/00.txt");
    const auto r = test::run_command(app + " --mode online --out " + (tmp / "bare").string());
    INFO(r.output);
    REQUIRE(r.exit_code == 0);
    CHECK(io::read_poses(tmp / "bare/poses_optimized.txt").size() == gt.size());
    CHECK(io::read_file(tmp / "bare/summary.yaml").find("odometry: {scans: 25,") != std::string::npos);
  }
  SECTION("two robots, each with its own front end") {
    const auto r = test::run_command(app + " --mode online --odometry lidar --robots 2 --out " + (tmp / "two").string());
    INFO(r.output);
    REQUIRE(r.exit_code == 0);
    const std::string summary = io::read_file(tmp / "two/summary.yaml");
    CHECK(summary.find("robot_0_odometry_source: lidar") != std::string::npos);
    CHECK(summary.find("robot_1_odometry: {scans: 12,") != std::string::npos);
  }
  SECTION("map-query cannot place queries with it") {
    const auto r = test::run_command(app + " --odometry lidar --mode map-query --out " + (tmp / "mq").string());
    CHECK(r.exit_code == 1);
    CHECK(r.output.find("--odometry lidar works with --mode online") != std::string::npos);
  }
}
