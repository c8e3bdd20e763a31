// segmap-dataset info / merge / export-ply / extract errors, on the tiny dataset fixture.

#include <fstream>

#include <H5Cpp.h>
#include <catch2/catch.hpp>

#include "segmap/common/error.hpp"
#include "segmap/dataset/segment_dataset.hpp"
#include "segmap/io/atomic_file.hpp"
#include "test_support.hpp"

using namespace segmap;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

TEST_CASE("segmap-dataset info, merge and export-ply on the tiny dataset", "[dataset_tools][app][e2e]") {
  const std::string app = test::app_path("segmap-dataset");
  const auto info = test::run_command(app + " info " SEGMAP_DATASET_TINY);
  INFO(info.output);
  REQUIRE(info.exit_code == 0);
  CHECK_THAT(info.output, Contains("schema version:  1") && Contains("correspondences") && Contains("total"));

  test::TempDir t;
  fs::copy_file(SEGMAP_DATASET_TINY, t / "copy.h5");  // the same file twice is refused: a merge joins distinct files
  const auto same = test::run_command(app + " merge " SEGMAP_DATASET_TINY " " SEGMAP_DATASET_TINY " --out " +
                                      (t / "m.h5").string());
  CHECK(same.exit_code == 1);
  CHECK_THAT(same.output, Contains("tiny.h5: is given twice to merge"));
  const auto merged = test::run_command(app + " merge " SEGMAP_DATASET_TINY " " + (t / "copy.h5").string() + " --out " +
                                        (t / "m.h5").string());
  INFO(merged.output);
  REQUIRE(merged.exit_code == 0);
  const auto one = dataset::read_hdf5(SEGMAP_DATASET_TINY), two = dataset::read_hdf5(t / "m.h5");
  CHECK(two.observations.size() == 2 * one.observations.size());
  CHECK(two.sequences.size() == 2);
  CHECK(two.num_classes == 2 * one.num_classes);

  const auto track = one.observations.back().track;
  const auto ply = test::run_command(app + " export-ply " SEGMAP_DATASET_TINY " --segment " + std::to_string(track) +
                                     " --out " + (t / "s.ply").string());
  INFO(ply.output);
  REQUIRE(ply.exit_code == 0);
  std::ifstream in(t / "s.ply");
  std::string first;
  std::getline(in, first);
  CHECK(first == "ply");
  std::size_t n = 0;
  for (const auto& o : one.observations)
    if (o.track == track) n += o.points.size();
  CHECK_THAT(ply.output, Contains(std::to_string(n) + " points"));
  std::string header, line;
  while (std::getline(in, line) && line != "end_header") header += line + "\n";
  CHECK_THAT(header, Contains("element vertex " + std::to_string(n) + "\n"));
  const auto pcd = test::run_command(app + " export-ply " SEGMAP_DATASET_TINY " --segment " + std::to_string(track) +
                                     " --out " + (t / "s.pcd").string());
  REQUIRE(pcd.exit_code == 0);
  CHECK(io::read_file(t / "s.pcd").find("POINTS " + std::to_string(n) + "\n") != std::string::npos);
  const auto missing = test::run_command(app + " export-ply " SEGMAP_DATASET_TINY " --segment 99999999 --out " +
                                         (t / "x.ply").string());
  CHECK(missing.exit_code == 1);
  CHECK_THAT(missing.output, Contains("has no segment 99999999"));
  CHECK_FALSE(fs::exists(t / "x.ply"));
}

TEST_CASE("a dataset with another schema version is refused with a clear error", "[dataset_tools][e2e]") {
  test::TempDir t;
  fs::copy_file(SEGMAP_DATASET_TINY, t / "v.h5");
  {
    H5::H5File f((t / "v.h5").string(), H5F_ACC_RDWR);
    const int v = 99;
    f.openAttribute("schema_version").write(H5::PredType::NATIVE_INT32, &v);
  }
  CHECK_THROWS_WITH(dataset::read_hdf5(t / "v.h5"), Contains("checksum mismatch"));  // changed after writing
  const auto sealed = test::run_command(test::app_path("segmap-dataset") + " seal " + (t / "v.h5").string());
  INFO(sealed.output);
  REQUIRE(sealed.exit_code == 0);  // the edit was ours: trust it
  CHECK_THROWS_AS(dataset::read_hdf5(t / "v.h5"), InputError);
  CHECK_THROWS_WITH(dataset::read_hdf5(t / "v.h5"), Contains("v.h5") && Contains("schema version 99") &&
                                                        Contains("reads version 1"));
  const auto r = test::run_command(test::app_path("segmap-dataset") + " info " + (t / "v.h5").string());
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Contains("schema version 99"));
}

TEST_CASE("segmap-dataset extract: usage errors are one line and leave no output", "[dataset_tools][app][e2e]") {
  const std::string app = test::app_path("segmap-dataset");
  test::TempDir t;
  auto r = test::run_command(app + " extract --kitti " + t.path().string() + " --sequences 00 --out " +
                             (t / "o.h5").string());
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Contains("velodyne") && Contains("no such folder"));
  CHECK(std::count(r.output.begin(), r.output.end(), '\n') == 1);
  CHECK_FALSE(fs::exists(t / "o.h5"));
  r = test::run_command(app + " extract --kitti x --set correspondences.min_jacard=0.2 --out " + (t / "o.h5").string());
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Contains("did you mean 'correspondences.min_jaccard'"));
  r = test::run_command(app + " extract --kitti x --set correspondences.min_jaccard=1.5 --out " + (t / "o.h5").string());
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Contains("out of range"));
}
