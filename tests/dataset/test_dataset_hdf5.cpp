// The HDF5 dataset: round trip, and clear errors on bad files.

#include <fstream>
#include <limits>
#include <random>

#include <unistd.h>

#include <catch2/catch.hpp>

#include <H5Cpp.h>

#include "segmap/common/error.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/dataset/segment_dataset.hpp"
#include "test_support.hpp"

using namespace segmap;
using namespace segmap::dataset;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {
SegmentDataset random_dataset(unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-10, 10);
  SegmentDataset d;
  d.sequences = {{"00", "/data/kitti"}, {"05", "/data/kitti"}};
  d.num_classes = 4;
  d.config_yaml = "jaccard_min: 0.3\n";
  for (std::uint32_t i = 0; i < 25; ++i) {
    SegmentObservation o;
    o.sequence = i % 2;
    o.track = i / 3;
    o.scan = 100 + i;
    o.time = 0.1 * o.scan;
    o.robot_pose = Eigen::Translation3d(u(rng), u(rng), u(rng)) * Eigen::AngleAxisd(u(rng), Eigen::Vector3d::UnitZ());
    o.centroid = Eigen::Vector3d(u(rng), u(rng), u(rng));
    o.T_world_local = Eigen::Translation3d(o.centroid) * Pose::Identity();
    o.points.resize(i == 7 ? 0 : 50 + 13 * i);
    for (auto& p : o.points) p = Eigen::Vector3f(u(rng), u(rng), u(rng));
    o.semantic = static_cast<std::uint16_t>(i * 10);
    o.instance = static_cast<std::uint16_t>(i);
    o.segment_class = static_cast<SegmentClass>(i % 3);
    o.class_id = static_cast<std::int32_t>(i % 5) - 1;
    o.split = i % 3 == 0 ? Split::kValidation : Split::kTrain;
    d.observations.push_back(o);
  }
  d.correspondences = {{1, 4, 0.45, 1.2, Split::kTrain}, {2, 9, 0.31, 2.9, Split::kValidation}};
  d.merges = {{0, 105, 3, 1}};
  return d;
}
}  // namespace

TEST_CASE("HDF5 dataset round trip keeps every observation, correspondence and merge", "[dataset]") {
  test::TempDir dir;
  const auto d = random_dataset(1);
  write_hdf5(dir / "d.h5", d);
  CHECK_FALSE(fs::exists(dir.path() / ("d.h5.tmp-" + std::to_string(::getpid()))));
  const auto r = read_hdf5(dir / "d.h5");
  REQUIRE(r.sequences.size() == 2);
  CHECK(r.sequences[1].name == "05");
  CHECK(r.num_classes == 4);
  CHECK(r.config_yaml == d.config_yaml);
  REQUIRE(r.observations.size() == d.observations.size());
  for (std::size_t i = 0; i < d.observations.size(); ++i) {
    const auto &a = d.observations[i], &b = r.observations[i];
    CHECK(a.sequence == b.sequence);
    CHECK(a.track == b.track);
    CHECK(a.scan == b.scan);
    CHECK(a.time == b.time);
    CHECK(a.robot_pose.matrix() == b.robot_pose.matrix());
    CHECK(a.T_world_local.matrix() == b.T_world_local.matrix());
    CHECK(a.centroid == b.centroid);
    CHECK(a.points == b.points);
    CHECK(a.semantic == b.semantic);
    CHECK(a.instance == b.instance);
    CHECK(a.segment_class == b.segment_class);
    CHECK(a.class_id == b.class_id);
    CHECK(a.split == b.split);
  }
  REQUIRE(r.correspondences.size() == 2);
  CHECK(r.correspondences[1].b == 9);
  CHECK(r.correspondences[1].jaccard == 0.31);
  CHECK(r.correspondences[1].split == Split::kValidation);
  REQUIRE(r.merges.size() == 1);
  CHECK(r.merges[0].into == 1);
}

TEST_CASE("an empty dataset round-trips", "[dataset]") {
  test::TempDir dir;
  SegmentDataset d;
  d.sequences = {{"00", "x"}};
  write_hdf5(dir / "e.h5", d);
  const auto r = read_hdf5(dir / "e.h5");
  CHECK(r.observations.empty());
  CHECK(r.correspondences.empty());
}

TEST_CASE("world points and the last observation of each track", "[dataset]") {
  auto d = random_dataset(2);
  const auto& o = d.observations[3];
  const auto w = o.world_points();
  REQUIRE(w.size() == o.points.size());
  CHECK((w[0].cast<double>() - (o.T_world_local * o.points[0].cast<double>())).norm() < 1e-4);
  const auto last = d.last_observation_of_each();
  for (auto i : last)
    for (const auto& x : d.observations)
      if (x.sequence == d.observations[i].sequence && x.track == d.observations[i].track)
        CHECK(x.scan <= d.observations[i].scan);
}

TEST_CASE("corrupt, truncated, foreign and wrong-version files give clear errors", "[dataset]") {
  test::TempDir dir;
  write_hdf5(dir / "d.h5", random_dataset(3));
  // Truncated: cut the file in half.
  fs::copy_file(dir / "d.h5", dir / "cut.h5");
  fs::resize_file(dir / "cut.h5", fs::file_size(dir / "cut.h5") / 2);
  CHECK_THROWS_AS(read_hdf5(dir / "cut.h5"), InputError);
  CHECK_THROWS_WITH(read_hdf5(dir / "cut.h5"), Contains("cut.h5"));
  // Not HDF5 at all.
  test::write_text(dir / "text.h5", "hello\n");
  CHECK_THROWS_WITH(read_hdf5(dir / "text.h5"), Contains("text.h5: not a segmap dataset"));
  // One byte changed in the middle: refused by the checksum before HDF5 sees it.
  fs::copy_file(dir / "d.h5", dir / "flip.h5");
  {
    std::string bytes = io::read_file(dir / "flip.h5");
    bytes[bytes.size() / 2] ^= 0x10;
    io::write_file_atomic(dir / "flip.h5", bytes);
  }
  CHECK_THROWS_WITH(read_hdf5(dir / "flip.h5"), Contains("flip.h5: corrupt dataset: checksum mismatch"));
  CHECK_THROWS_WITH(read_hdf5(dir / "cut.h5"), Contains("cut.h5: truncated or extended dataset"));
  CHECK_THROWS_WITH(read_hdf5(dir / "missing.h5"), Contains("missing.h5: no such file"));
  // Unwritable output.
  test::write_text(dir / "blocker", "x");
  CHECK_THROWS_AS(write_hdf5(dir / "blocker" / "d.h5", random_dataset(3)), OutputError);
  // A folder where the file should go: the real reason, not a guess.
  fs::create_directories(dir / "taken.h5");
  CHECK_THROWS_WITH(write_hdf5(dir / "taken.h5", random_dataset(3)), Contains("taken.h5") && Contains("existing folder"));
}

TEST_CASE("a dataset without the checksum block is refused until sealed; sealing keeps its content", "[dataset][e2e]") {
  test::TempDir dir;
  const auto d = random_dataset(3);
  write_hdf5(dir / "d.h5", d);
  // The same HDF5 content without the block: what segmap wrote before it, or another program.
  const std::string bytes = io::read_file(dir / "d.h5");
  REQUIRE(bytes.compare(0, 23, "SEGMAP-DATASET-CHECKSUM") == 0);
  REQUIRE(bytes.compare(512, 4, "\x89HDF") == 0);
  // The same HDF5 content without its user block (h5unjam, from hdf5-tools): what segmap wrote before
  // the block, or what another program writes.
  REQUIRE(test::run_command("h5unjam -i " + (dir / "d.h5").string() + " -o " + (dir / "plain.h5").string() +
                            " -u " + (dir / "block.txt").string()).exit_code == 0);
  CHECK(io::read_file(dir / "plain.h5").compare(0, 4, "\x89HDF") == 0);
  CHECK_THROWS_WITH(read_hdf5(dir / "plain.h5"),
                    Contains("plain.h5: an HDF5 file without segmap's checksum block") && Contains("segmap-dataset seal"));
  seal_hdf5(dir / "plain.h5");
  CHECK(read_hdf5(dir / "plain.h5").observations.size() == d.observations.size());
  // A file changed in place through HDF5 (here: the user block's hash no longer matches) is resealed.
  fs::copy_file(dir / "d.h5", dir / "edited.h5");
  {
    H5::H5File f((dir / "edited.h5").string(), H5F_ACC_RDWR);
    const int classes = d.num_classes + 1;
    f.openAttribute("num_classes").write(H5::PredType::NATIVE_INT32, &classes);
  }
  CHECK_THROWS_WITH(read_hdf5(dir / "edited.h5"), Contains("edited.h5: corrupt dataset: checksum mismatch"));
  seal_hdf5(dir / "edited.h5");
  const auto back = read_hdf5(dir / "edited.h5");
  CHECK(back.num_classes == d.num_classes + 1);
  CHECK(back.observations.size() == d.observations.size());
  CHECK(back.correspondences.size() == d.correspondences.size());
  CHECK(fs::file_size(dir / "edited.h5") == fs::file_size(dir / "d.h5"));
}

TEST_CASE("poses that are not rigid transforms and non-finite centroids are refused, naming the observation", "[dataset]") {
  test::TempDir dir;
  auto d = random_dataset(4);
  d.observations[6].robot_pose.linear() *= 1.5;  // a scaled rotation
  write_hdf5(dir / "scaled.h5", d);
  CHECK_THROWS_WITH(read_hdf5(dir / "scaled.h5"),
                    Contains("scaled.h5") && Contains("observations/robot_pose of observation 6") &&
                        Contains("not a rigid transform"));
  d = random_dataset(4);
  d.observations[2].T_world_local.matrix().setZero();
  write_hdf5(dir / "zero.h5", d);
  CHECK_THROWS_WITH(read_hdf5(dir / "zero.h5"), Contains("observations/T_world_local of observation 2"));
  d = random_dataset(4);
  d.observations[9].centroid.y() = std::numeric_limits<double>::quiet_NaN();
  write_hdf5(dir / "nan.h5", d);
  CHECK_THROWS_WITH(read_hdf5(dir / "nan.h5"), Contains("observations/centroid of observation 9 is not finite"));
}
