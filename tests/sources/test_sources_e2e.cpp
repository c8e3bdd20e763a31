// One drive, three layouts: a KITTI folder, the bag and the folder of PCD scans segmap-convert makes of
// it. segmap-localize (online loop closure, map-query) and segmap-segment must give the same results on
// each: the same closures between the same scans and the same trajectory.

#include <fstream>
#include <sstream>

#include <catch2/catch.hpp>
#include <yaml-cpp/yaml.h>

#include "segmap/io/kitti.hpp"
#include "synthetic_drive.hpp"
#include "test_support.hpp"

using namespace segmap;
namespace fs = std::filesystem;
using Catch::Matchers::Contains;

namespace {

std::string read(const fs::path& p) {
  std::ifstream f(p);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

// The rows of a localizations.csv (online: one a loop closure; no run times in them).
std::vector<std::string> closure_rows(const fs::path& csv) {
  std::vector<std::string> rows;
  std::istringstream in(read(csv));
  std::string header, line;
  std::getline(in, header);
  while (std::getline(in, line)) rows.push_back(line);
  return rows;
}

}  // namespace

TEST_CASE("segmap-localize on a bag and on a PCD folder equals the KITTI folder it came from", "[sources][e2e]") {
  test::TempDir tmp("segmap-sources");
  const test::SyntheticTown town(8, 0.2);
  const PoseList gt = test::write_town_drive(town, tmp / "kitti", 1.3, 4.5, true);
  const std::string conv = test::app_path("segmap-convert");
  auto r = test::run_command(conv + " --kitti " + (tmp / "kitti").string() + " --to bag --out " + (tmp / "drive.bag").string());
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  r = test::run_command(conv + " --bag " + (tmp / "drive.bag").string() + " --topic /points --odometry-topic /odom --to pcd --out " +
                        (tmp / "pcd").string());
  INFO(r.output);
  REQUIRE(r.exit_code == 0);

  const std::string settings = " --no-plots --no-viewer --set segmentation.ground_removal.enabled=false"
                               " --set segmentation.local_map.radius_m=40 --set segmentation.local_map.voxel_size_m=0.2"
                               " --set segmentation.euclidean.growing_radius_m=0.35"
                               " --set segmentation.tracks.min_segment_points=40"
                               " --set localizer.time_filter_s=20 --set map.duplicate_time_window_s=20";
  const std::string odometry = " --odometry " + (tmp / "kitti/odometry/00.txt").string();
  const std::string loc = test::app_path("segmap-localize");
  const std::vector<std::pair<std::string, std::string>> sources{
      {"kitti", " --kitti " + (tmp / "kitti").string() + " --sequence 00"},
      {"bag", " --bag " + (tmp / "drive.bag").string() + " --topic /points --odometry-topic /odom"},
      {"pcd", " --scans " + (tmp / "pcd").string() + " --trajectory " + (tmp / "pcd/trajectory.txt").string() +
                  " --times " + (tmp / "pcd/times.txt").string()}};
  for (const auto& [name, args] : sources) {
    INFO(name);
    r = test::run_command(loc + args + settings + odometry + " --mode online --out " + (tmp / ("on-" + name)).string());
    INFO(r.output);
    REQUIRE(r.exit_code == 0);
    r = test::run_command(loc + args + settings + " --mode map-query --set map_scans=116 --out " +
                          (tmp / ("mq-" + name)).string());
    INFO(r.output);
    REQUIRE(r.exit_code == 0);
  }
  const auto kitti_closures = closure_rows(tmp / "on-kitti/localizations.csv");
  REQUIRE(kitti_closures.size() > 0);
  const PoseList kitti_poses = io::read_poses(tmp / "on-kitti/poses_optimized.txt");
  REQUIRE(kitti_poses.size() == gt.size());
  const YAML::Node kitti_mq = YAML::LoadFile((tmp / "mq-kitti/summary.yaml").string());
  for (const char* name : {"bag", "pcd"}) {
    INFO(name);
    // Scans, times and poses are the same numbers (bit for bit for the points; the times through the bag's
    // nanosecond stamps), and the system is deterministic: the closures' rows are the same text, and the
    // trajectory the same to the printed digits.
    CHECK(closure_rows(tmp / (std::string("on-") + name) / "localizations.csv") == kitti_closures);
    const PoseList poses = io::read_poses(tmp / (std::string("on-") + name) / "poses_optimized.txt");
    REQUIRE(poses.size() == kitti_poses.size());
    double worst = 0;
    for (std::size_t i = 0; i < poses.size(); ++i)
      worst = std::max(worst, (poses[i].matrix() - kitti_poses[i].matrix()).cwiseAbs().maxCoeff());
    CHECK(worst < 1e-6);
    const YAML::Node mq = YAML::LoadFile((tmp / (std::string("mq-") + name) / "summary.yaml").string());
    CHECK(mq["segmap"]["localized"].as<long>() == kitti_mq["segmap"]["localized"].as<long>());
    CHECK(mq["segmap"]["correct"].as<long>() == kitti_mq["segmap"]["correct"].as<long>());
    CHECK(mq["segmap"]["localized"].as<long>() > 0);
  }
}
