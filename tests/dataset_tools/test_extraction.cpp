// Extraction on the simulator's tiny drive: HDF5 round trip and ground truth against the
// simulator's true instance ids. One simulated sequence is shared by the test cases.

#include <catch2/catch.hpp>

#include "extraction.hpp"
#include "segmap/common/error.hpp"
#include "test_support.hpp"

using namespace segmap;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {
// Written by the CTest fixture simulate_tiny_fixture (tests/dataset_tools/CMakeLists.txt).
fs::path tiny_sim() {
  const fs::path p = SEGMAP_SIM_TINY;
  if (!fs::exists(p / "poses" / "00.txt"))
    FAIL("missing " << p << ": run the simulate_tiny_fixture test first (ctest does)");
  return p;
}

struct Extracted {
  dataset::SegmentDataset data;
  std::vector<tools::CandidatePair> candidates;
};
const Extracted& tiny_dataset() {
  static Extracted e;
  static bool done = false;
  if (!done) {
    const auto seq = io::KittiSequence::open(tiny_sim(), "00");
    tools::ExtractionConfig cfg;
    e.data = tools::extract_sequence(seq, tiny_sim().string(), cfg);
    e.candidates = tools::add_ground_truth(e.data, cfg);
    done = true;
  }
  return e;
}
}  // namespace

// One test case (one process, one extraction) with a section per property.
TEST_CASE("extraction of the tiny simulated drive", "[dataset_tools][sim]") {
  SECTION("it round-trips through HDF5 unchanged") {
    const auto& d = tiny_dataset().data;
    REQUIRE(d.observations.size() > 100);
    test::TempDir out;
    dataset::write_hdf5(out / "tiny.h5", d);
    const auto r = dataset::read_hdf5(out / "tiny.h5");
    REQUIRE(r.observations.size() == d.observations.size());
    for (std::size_t i = 0; i < d.observations.size(); ++i) {
      const auto &a = d.observations[i], &b = r.observations[i];
      REQUIRE(a.points == b.points);
      CHECK(a.track == b.track);
      CHECK(a.scan == b.scan);
      CHECK(a.time == b.time);
      CHECK(a.centroid == b.centroid);
      CHECK(a.robot_pose.matrix() == b.robot_pose.matrix());
      CHECK(a.T_world_local.matrix() == b.T_world_local.matrix());
      CHECK(a.semantic == b.semantic);
      CHECK(a.instance == b.instance);
      CHECK(a.class_id == b.class_id);
      CHECK(a.split == b.split);
    }
    REQUIRE(r.correspondences.size() == d.correspondences.size());
    REQUIRE(r.merges.size() == d.merges.size());
    CHECK(r.num_classes == d.num_classes);
  }

  SECTION("observations grow, stay in their scan's range and carry the simulated labels") {
    const auto& d = tiny_dataset().data;
    std::size_t labelled = 0, buildings = 0;
    for (std::size_t i = 0; i < d.observations.size(); ++i) {
      const auto& o = d.observations[i];
      CHECK(o.points.size() >= 100);    // the pipeline's reporting minimum
      CHECK(o.points.size() <= 15000);  // and maximum
      // Within the 50 m local map around the robot (plus the segment's extent).
      CHECK((o.centroid - o.robot_pose.translation()).head<2>().norm() < 80.0);
      if (i > 0 && d.observations[i - 1].track == o.track) {
        CHECK(d.observations[i - 1].scan < o.scan);
        CHECK(double(o.points.size()) >= 1.1 * double(d.observations[i - 1].points.size()) - 1e-9);
      }
      labelled += o.instance != 0;
      buildings += o.segment_class == SegmentClass::kBuilding;
    }
    CHECK(labelled > d.observations.size() * 9 / 10);
    CHECK(buildings > 0);
  }

  SECTION("it has correspondences, and at least 95 % join the same simulated instance") {
    const auto& e = tiny_dataset();
    const auto& d = e.data;
    REQUIRE(d.correspondences.size() >= 10);
    std::size_t same = 0;
    for (const auto& c : d.correspondences) {
      const auto &a = d.observations[c.a], &b = d.observations[c.b];
      CHECK(std::abs(a.time - b.time) > 30.0);
      CHECK(c.jaccard >= 0.3);
      same += a.instance != 0 && a.instance == b.instance;
    }
    const double precision = double(same) / double(d.correspondences.size());
    WARN("tiny drive: " << d.correspondences.size() << " correspondences, precision against instances "
                        << precision);
    CHECK(precision >= 0.95);
    CHECK(d.num_classes > 0);
  }
}

TEST_CASE("extraction refuses a sequence without poses and an empty frame range", "[dataset_tools][sim]") {
  test::TempDir t;
  fs::create_directories(t / "sequences");
  fs::copy(tiny_sim() / "sequences" / "00", t / "sequences" / "00", fs::copy_options::recursive);
  const auto no_poses = io::KittiSequence::open(t.path(), "00");
  CHECK_THROWS_WITH(tools::extract_sequence(no_poses, "x", {}), Contains("needs ground-truth poses"));
  const auto seq = io::KittiSequence::open(tiny_sim(), "00");
  tools::ExtractionConfig cfg;
  cfg.first_frame = 100000;
  CHECK_THROWS_WITH(tools::extract_sequence(seq, "x", cfg), Contains("no scans to extract"));
}
