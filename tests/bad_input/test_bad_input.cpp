// The bad-input corpus (issue #20): broken copies of the tiny simulated drive and of its dataset,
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

TEST_CASE("bad input: broken drives are refused by every reader, naming the file", "[bad_input][app]") {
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
          "[bad_input][app]") {
  test::TempDir t("segmap-bad-times");
  const fs::path d = t / "drive";
  copy_drive(d);
  // The tiny drive's stamp: its scans need de-skewing with the motion of the poses and times.
  for (const char* f : {io::kSimulateStampFile, io::kSimulateDoneFile})
    fs::copy_file(fs::path(SEGMAP_SIM_TINY) / "sequences/00" / f, d / "sequences/00" / f);
  REQUIRE(io::KittiSequence::open(d, "00").needs_deskew());
  replace_line(d / "sequences/00/times.txt", 7, "0.3");  // frame 6 before frame 4
  const fs::path out = t / "out.h5";
  check_refused(run("segmap-dataset", extract_args(d, out)), "times.txt: frames 4 and 6 have times");
  CHECK_FALSE(fs::exists(out));
  check_refused(run("segmap-segment", "--quiet --kitti " + d.string()), "times.txt: frames 4 and 6 have times");
}

TEST_CASE("bad input: empty and all-NaN scans are read as empty, warned and counted in the summary", "[bad_input][app]") {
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
}

TEST_CASE("bad input: broken datasets, configs, flags and model files", "[bad_input][app]") {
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
  check_refused(run("segmap-dataset", "merge " SEGMAP_DATASET_TINY " " SEGMAP_DATASET_TINY " --out " + (t / "taken.h5").string()),
                "taken.h5: cannot rename the temporary file into place: it is an existing folder");
  for (const auto& e : fs::directory_iterator(t.path()))
    CHECK(e.path().filename().string().find(".tmp-") == std::string::npos);  // the temporary file is gone
}
