// The bad-input corpus: broken copies of the tiny simulated drive and of its dataset,
// each run through the programs that read it. Every case asserts the exit status, a message that
// names the broken file (and line where there is one), and that no output exists under its final
// name. The policy behind it: docs/architecture.md, "Bad input".

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#include <catch2/catch.hpp>

#include "segmap/io/atomic_file.hpp"
#include "segmap/io/kitti.hpp"
#include "test_support.hpp"

using namespace segmap;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

constexpr std::size_t kFrames = 25;

// The first kFrames scans of the tiny drive, with its calibration, times, poses and odometry.
void copy_drive(const fs::path& to) {
  const fs::path from = SEGMAP_SIM_TINY;
  fs::create_directories(to / "sequences/00/velodyne");
  fs::create_directories(to / "sequences/00/labels");
  for (const char* f : {"calib.txt", "times.txt"}) fs::copy_file(from / "sequences/00" / f, to / "sequences/00" / f);
  for (const char* d : {"poses", "odometry"}) {
    fs::create_directories(to / d);
    fs::copy_file(from / d / "00.txt", to / d / "00.txt");
  }
  for (std::size_t f = 0; f < kFrames; ++f) {
    const std::string name = io::frame_name(f);
    fs::copy_file(from / "sequences/00/velodyne" / (name + ".bin"), to / "sequences/00/velodyne" / (name + ".bin"));
    fs::copy_file(from / "sequences/00/labels" / (name + ".label"), to / "sequences/00/labels" / (name + ".label"));
  }
}

// Replaces line `line` (1-based) of a text file.
void replace_line(const fs::path& file, std::size_t line, const std::string& text) {
  std::istringstream in(io::read_file(file));
  std::string out, l;
  for (std::size_t i = 1; std::getline(in, l); ++i) out += (i == line ? text : l) + "\n";
  test::write_text(file, out);
}

struct Run {
  test::CommandResult r;
  std::string cmd;
};
Run run(const std::string& app, const std::string& args) {
  const std::string cmd = test::app_path(app) + " " + args;
  return {test::run_command(cmd), cmd};
}

// The failure contract: non-zero exit, one "<app>: error: ..." line naming `needle`.
void check_refused(const Run& x, const std::string& needle) {
  INFO(x.cmd << "\n" << x.r.output);
  CHECK(x.r.exit_code == 1);
  CHECK_THAT(x.r.output, Contains("error: ") && Contains(needle));
}

std::string extract_args(const fs::path& drive, const fs::path& out, const std::string& extra = "") {
  return "extract --kitti " + drive.string() + " --sequences 00 --config " SEGMAP_SOURCE_DIR
         "/configs/dataset/sim.yaml --out " + out.string() + " " + extra;
}

}  // namespace

TEST_CASE("bad input: broken drives are refused by every reader, naming the file", "[bad_input][app][e2e]") {
  test::TempDir t("segmap-bad-drive");
  const fs::path good = t / "good";
  copy_drive(good);
  const std::string info = "--kitti ";
  REQUIRE(run("segmap-kitti-info", info + good.string()).r.exit_code == 0);

  struct Case {
    const char* what;
    void (*brk)(const fs::path&);
    const char* needle;
  };
  const Case cases[] = {
      {"a truncated scan",
       [](const fs::path& d) { fs::resize_file(d / "sequences/00/velodyne/000007.bin", 16 * 100 + 5); },
       "000007.bin: size 1605 bytes is not a multiple of 16"},
      {"a pose with a NaN", [](const fs::path& d) { replace_line(d / "poses/00.txt", 4, "1 0 0 nan 0 1 0 0 0 0 1 0"); },
       "poses/00.txt:4: pose has a non-finite value"},
      {"a scaled rotation", [](const fs::path& d) { replace_line(d / "poses/00.txt", 5, "2 0 0 0 0 2 0 0 0 0 2 0"); },
       "poses/00.txt:5: the pose is not a rigid transform"},
      {"an all-zero pose", [](const fs::path& d) { replace_line(d / "poses/00.txt", 6, "0 0 0 0 0 0 0 0 0 0 0 0"); },
       "poses/00.txt:6: the pose is not a rigid transform"},
      {"a pose at 1e30 m", [](const fs::path& d) { replace_line(d / "poses/00.txt", 3, "1 0 0 1e30 0 1 0 0 0 0 1 0"); },
       "poses/00.txt:3: the pose is not a rigid transform"},
      {"too few poses",
       [](const fs::path& d) {
         std::istringstream in(io::read_file(d / "poses/00.txt"));
         std::string out, l;
         for (int i = 0; i < 10 && std::getline(in, l); ++i) out += l + "\n";
         test::write_text(d / "poses/00.txt", out);
       },
       "poses/00.txt: has 10 poses"},
      {"a malformed calibration", [](const fs::path& d) { test::write_text(d / "sequences/00/calib.txt", "Tr: 1 0 0\n"); },
       "calib.txt:1: Tr needs 12 numbers"},
      {"a label file of another scan",
       [](const fs::path& d) {
         fs::copy_file(d / "sequences/00/labels/000002.label", d / "sequences/00/labels/000009.label",
                       fs::copy_options::overwrite_existing);
       },
       "000009.label"},
      {"a killed simulator run",
       [](const fs::path& d) { test::write_text(d / "sequences/00" / io::kSimulateStampFile, "# segmap-simulate run stamp\n"); },
       "segmap-simulate did not finish writing this sequence"},
      {"a run stamp whose motion distortion is not a boolean",
       [](const fs::path& d) {
         const std::string stamp = "# segmap-simulate run stamp\nsensor:\n  motion_distortion: maybe\n";
         test::write_text(d / "sequences/00" / io::kSimulateStampFile, stamp);
         test::write_text(d / "sequences/00" / io::kSimulateDoneFile, stamp);
       },
       ".segmap-simulate.yaml:3: sensor.motion_distortion is 'maybe', expected true or false"},
  };
  int n = 0;
  for (const Case& c : cases) {
    SECTION(c.what) {
      const fs::path bad = t / ("bad" + std::to_string(n));
      copy_drive(bad);
      c.brk(bad);
      const fs::path out = t / "out.h5";
      const bool labels_case = std::strstr(c.needle, ".label") != nullptr;  // found when the scan is read
      if (!labels_case) check_refused(run("segmap-kitti-info", info + bad.string()), c.needle);
      check_refused(run("segmap-dataset", extract_args(bad, out)), c.needle);
      CHECK_FALSE(fs::exists(out));
      const fs::path loc = t / "loc";
      check_refused(run("segmap-localize", "--kitti " + bad.string() + " --descriptor eigen --config " SEGMAP_SOURCE_DIR
                                           "/configs/localize/sim.yaml --mode online --out " + loc.string()),
                    c.needle);
      CHECK_FALSE(fs::exists(loc / "summary.yaml"));
    }
    ++n;
  }
}

TEST_CASE("bad input: a distorted drive whose times do not increase cannot be de-skewed, naming times.txt",
          "[bad_input][app][e2e]") {
  test::TempDir t("segmap-bad-times");
  const fs::path d = t / "drive";
  copy_drive(d);
  // The tiny drive's stamp: its scans need de-skewing with the motion of the poses and times.
  for (const char* f : {io::kSimulateStampFile, io::kSimulateDoneFile})
    fs::copy_file(fs::path(SEGMAP_SIM_TINY) / "sequences/00" / f, d / "sequences/00" / f);
  REQUIRE(io::KittiSequence::open(d, "00").needs_deskew());
  replace_line(d / "sequences/00/times.txt", 7, "0.3");  // frame 6 before frame 4
  const fs::path out = t / "out.h5";
  check_refused(run("segmap-dataset", extract_args(d, out)), "times.txt:7: time 0.3 s is not after line 6's");
  CHECK_FALSE(fs::exists(out));
  check_refused(run("segmap-segment", "--quiet --kitti " + d.string()), "times must increase");
}

TEST_CASE("bad input: empty and all-NaN scans are read as empty, warned and counted in the summary", "[bad_input][app][e2e]") {
  test::TempDir t("segmap-bad-scans");
  const fs::path d = t / "drive";
  copy_drive(d);
  test::write_text(d / "sequences/00/velodyne/000004.bin", "");
  fs::remove(d / "sequences/00/labels/000004.label");
  std::string bytes = io::read_file(d / "sequences/00/velodyne/000011.bin");
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (std::size_t i = 0; i + 16 <= bytes.size(); i += 16) std::memcpy(&bytes[i], &nan, 4);
  io::write_file_atomic(d / "sequences/00/velodyne/000011.bin", bytes);

  const auto ex = run("segmap-dataset", extract_args(d, t / "out.h5"));
  INFO(ex.r.output);
  REQUIRE(ex.r.exit_code == 0);
  CHECK_THAT(ex.r.output, Contains("warning: sequence 00: 1 scan file(s) are empty") && Contains("000004.bin"));
  CHECK_THAT(ex.r.output, Contains("1 scan(s) have no finite return") && Contains("000011.bin"));
  const auto loc = run("segmap-localize", "--kitti " + d.string() + " --descriptor eigen --config " SEGMAP_SOURCE_DIR
                                          "/configs/localize/sim.yaml --mode online --out " + (t / "loc").string());
  INFO(loc.r.output);
  REQUIRE(loc.r.exit_code == 0);
  CHECK_THAT(io::read_file(t / "loc/summary.yaml"),
             Contains("scan_problems: {empty_files: 1, all_nonfinite_scans: 1, scans_with_nonfinite: 1"));
  // As queries (map-query, the first 3 scans the map): neither is scored; they are reported apart.
  const auto mq = run("segmap-localize", "--kitti " + d.string() + " --descriptor eigen --config " SEGMAP_SOURCE_DIR
                                         "/configs/localize/sim.yaml --mode map-query --set map_scans=3 --no-plots --out " +
                                             (t / "mq").string());
  INFO(mq.r.output);
  REQUIRE(mq.r.exit_code == 0);
  const std::string summary = io::read_file(t / "mq/summary.yaml");
  CHECK_THAT(summary, Contains("\nqueries: 20\n") && Contains("\nempty_scan_queries: 2\n"));
  const std::string csv = io::read_file(t / "mq/localizations.csv");
  CHECK(csv.find("\n4,segmap,") == std::string::npos);
  CHECK(csv.find("\n11,segmap,") == std::string::npos);
  CHECK(csv.find("\n12,segmap,") != std::string::npos);
}

TEST_CASE("bad input: broken datasets, configs, flags and model files", "[bad_input][app][e2e]") {
  test::TempDir t("segmap-bad-files");
  // A truncated dataset: training and evaluation refuse it, naming it; no run folder gets a model.
  fs::copy_file(SEGMAP_DATASET_TINY, t / "cut.h5");
  fs::resize_file(t / "cut.h5", fs::file_size(t / "cut.h5") / 3);
#ifdef SEGMAP_HAVE_TRAIN
  check_refused(run("segmap-train", "--data " + (t / "cut.h5").string() + " --out " + (t / "run").string() +
                                        " --epochs 1 --quiet --no-plot"),
                "cut.h5");
  CHECK_FALSE(fs::exists(t / "run/model.pt"));
#endif
  check_refused(run("segmap-eval", "--data " + (t / "cut.h5").string() + " --baseline eigen --out " + (t / "ev").string()),
                "cut.h5");
  CHECK_FALSE(fs::exists(t / "ev/summary.md"));
  // Not a model: the file is named.
  test::write_text(t / "model.pt", "not a TorchScript archive");
  check_refused(run("segmap-eval", "--data " SEGMAP_DATASET_TINY " --model m=" + (t / "model.pt").string() + " --out " +
                                       (t / "ev").string()),
                "model.pt");
  check_refused(run("segmap-localize", "--kitti " SEGMAP_SIM_TINY " --model " + (t / "model.pt").string() +
                                           " --out " + (t / "loc").string()),
                "model.pt");
  CHECK_FALSE(fs::exists(t / "loc/summary.yaml"));
  // A junk map file.
  test::write_text(t / "junk.map", "this is not a segment map");
  check_refused(run("segmap-localize", "--kitti " SEGMAP_SIM_TINY " --descriptor eigen --map " + (t / "junk.map").string() +
                                           " --out " + (t / "loc").string()),
                "junk.map");
  // A typo in a YAML file is named with its line; a value out of range with its source.
#ifdef SEGMAP_HAVE_TRAIN
  test::write_text(t / "typo.yaml", "epochs: 2\nlerning_rate: 0.001\n");
  check_refused(run("segmap-train", "--config " + (t / "typo.yaml").string() + " --print-config"),
                "typo.yaml: line 2: unknown config key 'lerning_rate' (did you mean 'learning_rate'?)");
  test::write_text(t / "range.yaml", "epochs: 2\nbatch_size: -8\n");
  check_refused(run("segmap-train", "--config " + (t / "range.yaml").string() + " --set seed=3 --print-config"),
                "range.yaml: line 2: config key 'batch_size' = -8 is out of range");
  check_refused(run("segmap-train", "--epochs -1 --print-config"), "--epochs -1: config key 'epochs' = -1 is out of range");
#endif
  check_refused(run("segmap-simulate", "--set sensor.beams=0 --out " + (t / "sim").string()), "--set sensor.beams=0");
  CHECK_FALSE(fs::exists(t / "sim/poses"));
  check_refused(run("segmap-localize", "--kitti " SEGMAP_SIM_TINY " --mode sideways --out " + (t / "loc").string()),
                "--mode sideways: config key 'mode' = 'sideways' is not one of");
  // An output path that is a folder: the real reason.
  fs::create_directories(t / "taken.h5");
  const auto taken = run("segmap-dataset", "merge " SEGMAP_DATASET_TINY " --out " + (t / "taken.h5").string());
  INFO(taken.r.output);
  CHECK(taken.r.exit_code == 2);  // a bad command line: refused when it is parsed
  CHECK_THAT(taken.r.output, Contains("taken.h5: the output path is an existing folder, not a file"));
  for (const auto& e : fs::directory_iterator(t.path()))
    CHECK(e.path().filename().string().find(".tmp-") == std::string::npos);  // the temporary file is gone
}

TEST_CASE("bad input: broken scan folders and bags are refused by every program that reads drives, before any output",
          "[bad_input][app][sources][e2e]") {
  test::TempDir t("segmap-bad-sources");
  const fs::path drive = t / "drive";
  copy_drive(drive);
  // A folder of the drive's scans with its velodyne poses (a trajectory in KITTI's format) and times.
  const auto seq = io::KittiSequence::open(drive, "00");
  auto make_folder = [&](const fs::path& dir) {
    fs::create_directories(dir / "scans");
    PoseList poses;
    for (std::size_t f : seq.frames()) {
      fs::copy_file(seq.scan_path(f), dir / "scans" / (io::frame_name(f) + ".bin"));
      poses.push_back(seq.pose_velo(f));
    }
    io::write_poses_file(dir / "trajectory.txt", poses);
    std::string times;
    for (std::size_t f : seq.frames()) times += std::to_string(seq.time(f)) + "\n";
    test::write_text(dir / "times.txt", times);  // one a scan (the drive's times.txt goes on beyond them)
  };
  auto folder_args = [](const fs::path& dir) {
    return "--scans " + (dir / "scans").string() + " --trajectory " + (dir / "trajectory.txt").string() + " --times " +
           (dir / "times.txt").string();
  };
  make_folder(t / "good");
  REQUIRE(run("segmap-kitti-info", folder_args(t / "good")).r.exit_code == 0);

  // Every program that reads a drive, on the same source arguments; none may leave its output.
  auto refused_everywhere = [&](const std::string& source, const std::string& needle) {
    check_refused(run("segmap-kitti-info", source), needle);
    const fs::path h5 = t / "out.h5";
    check_refused(run("segmap-dataset", "extract " + source + " --config " SEGMAP_SOURCE_DIR "/configs/dataset/sim.yaml --out " +
                                            h5.string()),
                  needle);
    CHECK_FALSE(fs::exists(h5));
    check_refused(run("segmap-segment", source + " --quiet"), needle);
    const fs::path loc = t / "loc";
    check_refused(run("segmap-localize", source + " --descriptor eigen --config " SEGMAP_SOURCE_DIR
                                                  "/configs/localize/sim.yaml --mode online --out " + loc.string()),
                  needle);
    CHECK_FALSE(fs::exists(loc / "summary.yaml"));
  };

  SECTION("a folder with a scan's name") {
    make_folder(t / "d1");
    fs::create_directories(t / "d1/scans/000099.bin");
    refused_everywhere(folder_args(t / "d1"), "000099.bin: has a scan's extension but is not a regular file");
  }
  SECTION("a truncated .bin in a folder") {
    make_folder(t / "d2");
    fs::resize_file(t / "d2/scans/000004.bin", 16 * 10 + 3);
    refused_everywhere(folder_args(t / "d2"), "000004.bin: size 163 bytes is not a multiple of 16");
  }
  SECTION("a trajectory shorter than the folder") {
    make_folder(t / "d3");
    std::istringstream in(io::read_file(t / "d3/trajectory.txt"));
    std::string out, l;
    for (int i = 0; i < 20 && std::getline(in, l); ++i) out += l + "\n";
    test::write_text(t / "d3/trajectory.txt", out);
    refused_everywhere(folder_args(t / "d3"), "trajectory.txt: 20 poses for the 25 scans");
  }
  SECTION("times that go backwards") {
    make_folder(t / "d4");
    replace_line(t / "d4/times.txt", 6, "0.01");
    refused_everywhere(folder_args(t / "d4"), "times.txt:6: time 0.01 s is not after line 5's 0.4 s: times must increase");
  }
  SECTION("a trajectory line that is not a pose") {
    make_folder(t / "d5");
    replace_line(t / "d5/trajectory.txt", 3, "1 2 3 4 5 6 7");
    refused_everywhere(folder_args(t / "d5"), "trajectory.txt:3: expected 12 numbers");
  }
  SECTION("options of one source with another") {
    refused_everywhere("--kitti " + drive.string() + " --topic /points", "--topic works with --bag only");
    refused_everywhere("--kitti " + drive.string() + " " + folder_args(t / "good"), "give one of --kitti, --scans and --bag");
  }
  SECTION("broken bags") {
    const fs::path bag = t / "drive.bag";
    const auto made = run("segmap-convert", "--kitti " + drive.string() + " --to bag --out " + bag.string());
    if (made.r.exit_code != 0 && made.r.output.find("writes no bags") != std::string::npos) {
      WARN("this build has no ROS 1: the bag cases are skipped (scripts/test.sh builds with ROS)");
      return;
    }
    INFO(made.r.output);
    REQUIRE(made.r.exit_code == 0);
    const std::string ok = "--bag " + bag.string() + " --topic /points --odometry-topic /odom";
    REQUIRE(run("segmap-kitti-info", ok).r.exit_code == 0);
    refused_everywhere("--bag " + bag.string() + " --topic /velodyne_points --odometry-topic /odom",
                       "drive.bag: no topic /velodyne_points (");
    refused_everywhere("--bag " + bag.string() + " --topic /odom", "drive.bag: topic /odom holds nav_msgs/Odometry messages");
    const fs::path half = t / "half.bag";
    {
      const std::string bytes = io::read_file(bag);
      test::write_text(half, bytes.substr(0, bytes.size() / 2));
    }
    refused_everywhere("--bag " + half.string() + " --topic /points", "half.bag: not a readable ROS 1 bag");
    refused_everywhere("--bag " + (t / "drive.bag.missing").string() + " --topic /points", "drive.bag.missing: no such file");
    test::write_text(t / "text.bag", "this is not a bag\n");
    refused_everywhere("--bag " + (t / "text.bag").string() + " --topic /points", "text.bag: not a readable ROS 1 bag");
  }
}
