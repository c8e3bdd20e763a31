// segmap-eval scan-pairs end to end: on synthetic planted scans, its errors, and on the real
// KITTI fixtures with a CNN (a tiny model trained here) beside the eigenvalue baseline.

#include <fstream>
#include <set>
#include <sstream>

#include <catch2/catch.hpp>

#include "../trainer/synthetic.hpp"
#include "planted_scans.hpp"
#include "segmap/evaluation/scan_pairs.hpp"
#include "segmap/io/atomic_file.hpp"
#include "test_support.hpp"

using namespace segmap;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

std::vector<std::vector<std::string>> csv_rows(const fs::path& p) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(io::read_file(p));
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> f;
    std::stringstream s(line);
    for (std::string x; std::getline(s, x, ',');) f.push_back(x);
    rows.push_back(f);
  }
  return rows;
}

const std::string kNoGround = " --set segmentation.ground_removal.enabled=false";

}  // namespace

TEST_CASE("segmap-eval scan-pairs scores the planted objects of two synthetic scans", "[evaluation][app][e2e]") {
  test::TempDir dir("segmap-scan-pairs-app");
  test::write_planted_scans(dir / "kitti");
  test::write_text(dir / "pairs.txt", "# the two scans\n00 0 1\n00 1 0-1\n");
  const auto r = test::run_command(test::app_path("segmap-eval") + " scan-pairs --kitti " + (dir / "kitti").string() +
                                   " --pairs " + (dir / "pairs.txt").string() + " --baseline eigen" + kNoGround +
                                   " --out " + (dir / "out").string());
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  const auto rows = csv_rows(dir / "out" / "scan_pairs.csv");
  REQUIRE(rows.size() == 3);  // header + 2 pairs x 1 descriptor
  CHECK(rows[0][0] == "descriptor");
  CHECK(rows[1][3] == "0");
  CHECK(rows[1][4] == "1");
  CHECK(rows[1][7] == "5");    // correspondences: the five objects
  CHECK(rows[1][8] == "10");   // queries: both directions
  CHECK(rows[1][10] == "1.0000");  // whole distinct objects: top-1
  CHECK(rows[2][4] == "0-1");
  CHECK(csv_rows(dir / "out" / "scan_pair_queries.csv").size() == 1 + 20);
  CHECK_THAT(io::read_file(dir / "out" / "scan_pairs.md"), Contains("| eigen | 20 | 1.000 |"));
}

TEST_CASE("segmap-eval scan-pairs: a pair naming a scan that does not exist fails before any work", "[evaluation][app][e2e]") {
  test::TempDir dir("segmap-scan-pairs-bad");
  test::write_planted_scans(dir / "kitti");
  const std::string base = test::app_path("segmap-eval") + " scan-pairs --kitti " + (dir / "kitti").string() +
                           " --baseline eigen --out " + (dir / "out").string();
  test::write_text(dir / "pairs.txt", "00 0 1\n00 0 7\n");
  auto r = test::run_command(base + " --pairs " + (dir / "pairs.txt").string());
  CHECK(r.exit_code != 0);
  CHECK_THAT(r.output, Contains("pairs.txt: pair '00 0 7': scan 7 does not exist"));
  CHECK_FALSE(fs::exists(dir / "out" / "scan_pairs.csv"));
  test::write_text(dir / "pairs.txt", "00 0\n");
  r = test::run_command(base + " --pairs " + (dir / "pairs.txt").string());
  CHECK(r.exit_code != 0);
  CHECK_THAT(r.output, Contains("pairs.txt:1: expected 'SEQUENCE A B'"));
  test::write_text(dir / "pairs.txt", "03 0 1\n");
  r = test::run_command(base + " --pairs " + (dir / "pairs.txt").string());
  CHECK(r.exit_code != 0);
  CHECK_THAT(r.output, Contains("03"));
  r = test::run_command(base + " --pairs " + (dir / "pairs.txt").string() + " --pairs " + (dir / "pairs.txt").string());
  CHECK(r.exit_code != 0);
  CHECK_THAT(r.output, Contains("one --pairs for every --kitti"));
  r = test::run_command(base + " --set segment_distance=2");
  CHECK(r.exit_code != 0);
  CHECK_THAT(r.output, Contains("segment_distance"));
  // Without --pairs: every pair of scans within pairs_within_m (the two scans are 3 m apart).
  r = test::run_command(base + kNoGround + " --set pairs_within_m=2");
  CHECK(r.exit_code != 0);
  CHECK_THAT(r.output, Contains("no two scans of sequence 00 lie within 2 m"));
  r = test::run_command(base + kNoGround + " --set pairs_within_m=5");
  INFO(r.output);
  CHECK(r.exit_code == 0);
  CHECK(csv_rows(dir / "out" / "scan_pairs.csv").size() == 2);
}

TEST_CASE("segmap-eval scan-pairs on the real KITTI fixtures reports the CNN for every pair", "[evaluation][app][kitti][e2e]") {
  const auto fixtures = test::kitti_fixtures("segmap-eval scan-pairs on the real fixtures");
  if (!fixtures) return;
  test::TempDir dir("segmap-scan-pairs-real");
  // A tiny CNN, trained for a few steps: this checks the reporting, not the descriptor.
  dataset::write_hdf5(dir / "train.h5", test::synthetic_dataset(4, 5, 1));
  test::write_text(dir / "tiny.yaml", R"(preprocessing: {grid_x: 8, grid_y: 8, grid_z: 8}
model: {architecture: custom, conv1_filters: 4, conv2_filters: 8, conv3_filters: 8, fc_size: 32, descriptor_size: 16, decoder_channels: 4}
epochs: 1
batch_size: 8
threads: 1
seed: 3
)");
  const auto t = test::run_command(test::app_path("segmap-train") + " --config " + (dir / "tiny.yaml").string() +
                                   " --data " + (dir / "train.h5").string() + " --out " + (dir / "run").string() +
                                   " --no-plot");
  INFO(t.output);
  REQUIRE(t.exit_code == 0);
  const std::string pairs = std::string(SEGMAP_SOURCE_DIR) + "/configs/eval/pairs-kitti-fixtures.txt";
  const auto r = test::run_command(test::app_path("segmap-eval") + " scan-pairs --kitti " + fixtures->string() +
                                   " --pairs " + pairs + " --model tiny=" + (dir / "run" / "model.pt").string() +
                                   " --baseline eigen --out " + (dir / "out").string());
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  const auto listed = evaluation::parse_scan_pairs(io::read_file(pairs), pairs);
  std::set<std::string> reported;
  for (const auto& row : csv_rows(dir / "out" / "scan_pairs.csv")) {
    if (row[0] != "tiny") continue;
    CHECK(std::stoi(row[8]) > 0);  // queries: real scans of the same street share segments
    reported.insert(row[2] + " " + row[3] + " " + row[4]);
  }
  for (const auto& p : listed) CHECK(reported.count(p.text()) == 1);
  CHECK_THAT(io::read_file(dir / "out" / "scan_pairs.md"), Contains("| tiny |") && Contains("| eigen |"));
  WARN(io::read_file(dir / "out" / "scan_pairs.md"));
}
