// segmap-simulate end to end: KITTI layout, determinism (also across thread counts),
// resuming, and one clear error line on bad input.

#include <algorithm>
#include <fstream>
#include <map>
#include <sstream>

#include <catch2/catch.hpp>

#include "segmap/app/yaml_config.hpp"
#include "segmap/io/kitti.hpp"
#include "segmap/sim/simulator.hpp"
#include "test_support.hpp"

using namespace segmap;
namespace fs = std::filesystem;

namespace {

const std::string kTiny = std::string(SEGMAP_SOURCE_DIR) + "/configs/sim/tiny.yaml";

test::CommandResult simulate(const fs::path& out, const std::string& extra = "") {
  return test::run_command(test::app_path("segmap-simulate") + " --quiet --config " + kTiny + " --out " + out.string() +
                           " --set sensor.azimuth_steps=400 --set output.max_scans=40 " + extra);
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Every regular file under root, relative path -> contents.
std::map<std::string, std::string> tree(const fs::path& root) {
  std::map<std::string, std::string> m;
  for (const auto& e : fs::recursive_directory_iterator(root))
    if (e.is_regular_file()) m[fs::relative(e.path(), root).string()] = slurp(e.path());
  return m;
}

std::size_t lines(const std::string& s) { return static_cast<std::size_t>(std::count(s.begin(), s.end(), '\n')); }

}  // namespace

TEST_CASE("simulator: segmap-simulate writes a KITTI sequence the reader accepts", "[simulator][app][e2e]") {
  test::TempDir dir("sim-app");
  const auto r = simulate(dir.path());
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  const auto seq = io::KittiSequence::open(dir.path(), "00");
  REQUIRE(seq.frames().size() == 40u);
  REQUIRE(seq.num_poses() == 40u);
  REQUIRE(seq.has_times());
  REQUIRE(seq.has_labels());
  REQUIRE(seq.calibration().P.has_value());
  CHECK(seq.calibration().Tr.linear()(2, 0) == Approx(0.99997).margin(1e-4));  // KITTI's own Tr
  for (std::size_t f : seq.frames()) {
    const auto scan = seq.read_scan(f);
    CHECK(scan.points.size() > 5000u);
    CHECK(scan.labels.size() == scan.points.size());
    CHECK(scan.dropped_nonfinite == 0u);
  }
  // The velodyne pose the reader reconstructs sits 1.8 m above the road (sensor.height_m), upright.
  const Pose T = seq.pose_velo(10);
  CHECK(T.linear()(2, 2) > 0.99);
  // The file's velodyne poses are the simulator's, relative to the first scan.
  {
    auto cfg = app::load_config<sim::SimConfig>(kTiny, {"sensor.azimuth_steps=400", "output.max_scans=40"});
    sim::Simulator simulator(cfg, "00");
    const Pose origin = simulator.drive().poses[0].inverse();
    for (std::size_t f : {0u, 17u, 39u})
      CHECK((seq.pose_velo(f).matrix() - (origin * simulator.drive().poses[f]).matrix()).norm() < 1e-6);
  }
  // As in KITTI, the first cam0 pose is the identity.
  CHECK((seq.pose_cam0(0).matrix() - Eigen::Matrix4d::Identity()).norm() < 1e-9);
  const auto odo = io::read_poses(dir / "odometry/00.txt");
  CHECK(odo.size() == 40u);
  CHECK((odo[0].matrix() - seq.pose_cam0(0).matrix()).norm() < 1e-9);
  CHECK(lines(slurp(dir / "sequences/00/times.txt")) == 40u);
  // No temporary files are left behind.
  for (const auto& e : fs::recursive_directory_iterator(dir.path()))
    CHECK(e.path().filename().string().find(".tmp-") == std::string::npos);
  // segmap-kitti-info reads it with labels.
  const auto info = test::run_command(test::app_path("segmap-kitti-info") + " --kitti " + dir.path().string());
  CHECK(info.exit_code == 0);
  CHECK(info.output.find("labels:         yes (40 of 40 scans)") != std::string::npos);
}

TEST_CASE("simulator: with output.town_frame two drives through one town share their ground-truth frame",
          "[simulator][app][e2e]") {
  test::TempDir dir("sim-town-frame");
  // Sequence 00 and another drive (sequence 01, another variant's route) of the same town.
  REQUIRE(simulate(dir.path(), "--set output.town_frame=true --set output.max_scans=10").exit_code == 0);
  const auto r = test::run_command(test::app_path("segmap-simulate") + " --quiet --config " + kTiny + " --out " +
                                   dir.path().string() + " --sequence 01 --set sensor.azimuth_steps=400 " +
                                   "--set output.max_scans=10 --set output.town_frame=true --set drive.waypoints=\"1,1 0,1 0,0\"");
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  for (const char* seq_id : {"00", "01"}) {
    const auto seq = io::KittiSequence::open(dir.path(), seq_id);
    auto cfg = app::load_config<sim::SimConfig>(kTiny, {"sensor.azimuth_steps=400", "output.max_scans=10"});
    if (std::string(seq_id) == "01") cfg.drive.waypoints = "1,1 0,1 0,0";
    sim::Simulator simulator(cfg, seq_id);
    // The town's own coordinates: the simulator's poses as they are, not relative to the first scan.
    for (std::size_t f : {0u, 9u})
      CHECK((seq.pose_velo(f).matrix() - simulator.drive().poses[f].matrix()).norm() < 1e-6);
    CHECK((seq.pose_cam0(0).matrix() - Eigen::Matrix4d::Identity()).norm() > 1.0);
    const auto odo = io::read_poses(dir / ("odometry/" + std::string(seq_id) + ".txt"));
    CHECK((odo[0].matrix() - seq.pose_cam0(0).matrix()).norm() < 1e-6);
  }
}

TEST_CASE("simulator: same seed gives byte-identical output whatever the thread count", "[simulator][app][e2e]") {
  test::TempDir a("sim-a"), b("sim-b"), c("sim-c");
  REQUIRE(simulate(a.path(), "--set output.threads=2").exit_code == 0);
  REQUIRE(simulate(b.path(), "--set output.threads=1").exit_code == 0);
  const auto ta = tree(a.path()), tb = tree(b.path());
  REQUIRE(ta.size() == tb.size());
  REQUIRE(ta.size() > 80u);
  for (const auto& [name, data] : ta) {
    INFO(name);
    REQUIRE(tb.count(name) == 1u);
    CHECK(tb.at(name) == data);
  }
  // Another seed is another town.
  REQUIRE(simulate(c.path(), "--seed 8").exit_code == 0);
  CHECK(tree(c.path()).at("sequences/00/velodyne/000005.bin") != ta.at("sequences/00/velodyne/000005.bin"));
}

TEST_CASE("simulator: with motion distortion the same seed gives byte-identical output, and the reader "
          "knows the scans need de-skewing", "[simulator][app][distortion][e2e]") {
  test::TempDir a("sim-dist-a"), b("sim-dist-b"), c("sim-nodist");
  REQUIRE(simulate(a.path(), "--set sensor.motion_distortion=true").exit_code == 0);
  REQUIRE(simulate(b.path(), "--set sensor.motion_distortion=true").exit_code == 0);
  REQUIRE(simulate(c.path(), "--set sensor.motion_distortion=false").exit_code == 0);
  const auto ta = tree(a.path()), tb = tree(b.path()), tc = tree(c.path());
  REQUIRE(ta.size() == tb.size());
  REQUIRE(ta.size() > 80u);
  for (const auto& [name, data] : ta) {
    INFO(name);
    REQUIRE(tb.count(name) == 1u);
    CHECK(tb.at(name) == data);
  }
  // Distortion changes the scans, not the poses, times or odometry; the stamp records it.
  CHECK(tc.at("sequences/00/velodyne/000020.bin") != ta.at("sequences/00/velodyne/000020.bin"));
  CHECK(tc.at("poses/00.txt") == ta.at("poses/00.txt"));
  CHECK(tc.at("odometry/00.txt") == ta.at("odometry/00.txt"));
  CHECK(tc.at("sequences/00/times.txt") == ta.at("sequences/00/times.txt"));
  CHECK(ta.at("sequences/00/.segmap-simulate.yaml").find("\n  motion_distortion: true\n") != std::string::npos);
  CHECK(tc.at("sequences/00/.segmap-simulate.yaml").find("\n  motion_distortion: false\n") != std::string::npos);
  CHECK(io::simulated_motion_distortion(a / "sequences/00/.segmap-simulate.yaml") == std::optional<bool>(true));
  CHECK(io::KittiSequence::open(a.path(), "00").needs_deskew());
  CHECK_FALSE(io::KittiSequence::open(c.path(), "00").needs_deskew());
  io::KittiReaderConfig compensated;
  compensated.motion_compensated = "yes";
  CHECK_FALSE(io::KittiSequence::open(a.path(), "00", compensated).needs_deskew());
  // segmap-kitti-info says so.
  const auto info = test::run_command(test::app_path("segmap-kitti-info") + " --kitti " + a.path().string());
  CHECK(info.output.find("motion:         not compensated") != std::string::npos);
}

TEST_CASE("simulator: an interrupted run resumes, another config starts over", "[simulator][app][e2e]") {
  test::TempDir dir("sim-resume");
  REQUIRE(simulate(dir.path()).exit_code == 0);
  const fs::path bin = dir / "sequences/00/velodyne/000007.bin";
  const fs::path done = dir / "sequences/00" / io::kSimulateDoneFile;
  CHECK(fs::exists(done));
  const std::string before = slurp(bin);
  // What a killed run leaves: the stamp, poses and times of the whole drive, some scans, no marker.
  fs::remove(bin);
  fs::remove(done);
  CHECK_THROWS_WITH(io::KittiSequence::open(dir.path(), "00"),
                    Catch::Contains("segmap-simulate did not finish writing this sequence (39 scans"));
  io::KittiReaderConfig partial;
  partial.accept_partial_simulation = true;
  CHECK(io::KittiSequence::open(dir.path(), "00", partial).frames().size() == 39);
  const auto info = test::run_command(test::app_path("segmap-kitti-info") + " --kitti " + dir.path().string());
  CHECK(info.exit_code == 1);
  CHECK_THAT(info.output, Catch::Contains("did not finish"));
  const auto r = simulate(dir.path());
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  CHECK(r.output.find("1 written, 39 kept") != std::string::npos);
  CHECK(slurp(bin) == before);
  CHECK(fs::exists(done));
  CHECK(io::KittiSequence::open(dir.path(), "00").frames().size() == 40);
  const auto r2 = simulate(dir.path(), "--set sensor.range_noise_m=0.05");
  CHECK(r2.output.find("40 written, 0 kept") != std::string::npos);
  CHECK(slurp(bin) != before);
}

TEST_CASE("simulator: bad input gives one error line and a non-zero exit", "[simulator][app][e2e]") {
  test::TempDir dir("sim-bad");
  const auto check_error = [](const test::CommandResult& r, const std::string& needle) {
    INFO(r.output);
    CHECK(r.exit_code != 0);
    CHECK(r.output.find(needle) != std::string::npos);
    CHECK(std::count(r.output.begin(), r.output.end(), '\n') == 1);
  };
  check_error(simulate(dir.path(), "--set world.bogus_key=1"), "bogus_key");
  check_error(simulate(dir.path(), "--set sensor.beams=0"), "out of range");
  // (Bad choices and waypoints off the grid are checked without starting the app:
  // tests/config and "waypoints parse and reject bad input".)
  test::write_text(dir / "bad.yaml", "sensor:\n  beamz: 64\n");
  check_error(test::run_command(test::app_path("segmap-simulate") + " --config " + (dir / "bad.yaml").string() + " --out " +
                                (dir / "o").string()),
              "beamz");
  // A file where the output folder should be.
  test::write_text(dir / "afile", "x");
  check_error(simulate(dir / "afile"), "afile");
  check_error(test::run_command(test::app_path("segmap-simulate") + " --config " + kTiny), "--out");
}
