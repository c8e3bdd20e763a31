// experiments/localization.sh --kitti on the real KITTI fixture scans (SEGMAP_KITTI_FIXTURES):
// the code path of the paper's setting (sequences 00 and 08, official layout), with the
// revisit classification checked against the fixtures' ground-truth poses.
#include <fstream>
#include <limits>

#include <catch2/catch.hpp>

#include "segmap/io/kitti.hpp"
#include "test_support.hpp"

using namespace segmap;
namespace fs = std::filesystem;

namespace {
std::string read(const fs::path& p) {
  std::ifstream f(p);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}
// Oracle: queries (all frames after the first `map_scans`) within `radius` of a map frame, by brute force.
std::size_t revisits(const io::KittiSequence& seq, std::size_t map_scans, double radius) {
  const auto& f = seq.frames();
  std::size_t n = 0;
  for (std::size_t q = map_scans; q < f.size(); ++q) {
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t m = 0; m < map_scans; ++m)
      best = std::min(best, (seq.pose_velo(f[q]).translation() - seq.pose_velo(f[m]).translation()).norm());
    n += best <= radius;
  }
  return n;
}
}  // namespace

TEST_CASE("experiments/localization.sh --kitti runs the paper's setting on real KITTI scans",
          "[localization][script][kitti][e2e]") {
  const auto root = test::kitti_fixtures("experiments/localization.sh --kitti");
  if (!root) return;
  test::TempDir tmp("segmap-localization-script");
  const fs::path out = tmp / "out";
  // No model: the eigenvalue descriptor with the Scan Context baselines; a map from one scan each.
  const std::string cmd = std::string("SEGMAP_BUILD_DIR='") + SEGMAP_BINARY_DIR + "' '" + SEGMAP_SOURCE_DIR +
                          "/experiments/localization.sh' '" + out.string() + "' --kitti '" + root->string() +
                          "' --model '' --map-scans 1";
  const auto r = test::run_command(cmd);
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  const std::string readme = read(out / "README.md");
  INFO(readme);
  CHECK(readme.find("## Map-query on KITTI 00") != std::string::npos);
  CHECK(readme.find("## Map-query on KITTI 08") != std::string::npos);
  CHECK(readme.find("| eigenvalue |") != std::string::npos);
  CHECK(readme.find("| Scan Context + ICP |") != std::string::npos);
  CHECK(readme.find("No CNN model was given") != std::string::npos);
  CHECK(readme.find("online loop closure skipped") != std::string::npos);  // the fixtures have no odometry
  CHECK(readme.find("segmap-localize --kitti") != std::string::npos);      // the commands
  for (const char* s : {"00", "08"}) {
    const auto seq = io::KittiSequence::open(*root, s);
    const std::string sum = read(out / (std::string("kitti") + s) / "eigen/summary.yaml");
    INFO("sequence " << s << "\n" << sum);
    CHECK(sum.find("queries: " + std::to_string(seq.frames().size() - 1) + "\n") != std::string::npos);
    CHECK(sum.find("revisit_queries: " + std::to_string(revisits(seq, 1, 5.0)) + "\n") != std::string::npos);
    CHECK(sum.find("revisit_queries_paper: " + std::to_string(revisits(seq, 1, 3.0)) + "\n") != std::string::npos);
    CHECK(fs::exists(out / (std::string("kitti") + s) / "eigen/pr_curve.csv"));
  }
  // Scans 720 and 1500 of 08 are 3.1 m apart: a revisit at 5 m, not at 3 m.
  CHECK(revisits(io::KittiSequence::open(*root, "08"), 1, 5.0) == 1);
  CHECK(revisits(io::KittiSequence::open(*root, "08"), 1, 3.0) == 0);

  SECTION("bad arguments are one clear line") {
    const auto bad = test::run_command(std::string("'") + SEGMAP_SOURCE_DIR + "/experiments/localization.sh' '" +
                                       (tmp / "x").string() + "' --kitti '" + (tmp / "nowhere").string() + "'");
    CHECK(bad.exit_code == 2);
    CHECK(bad.output.find("sequences/00 is missing") != std::string::npos);
  }
}
