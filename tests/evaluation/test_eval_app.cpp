// segmap-eval end to end on the tiny simulated dataset (the dataset_tiny CTest fixture).

#include <cstring>
#include <fstream>

#include <catch2/catch.hpp>

#include "segmap/dataset/segment_dataset.hpp"
#include "segmap/description/segment_describer.hpp"
#include "test_support.hpp"

using namespace segmap;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {
std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  return {std::istreambuf_iterator<char>(in), {}};
}
}  // namespace

TEST_CASE("segmap-eval writes the CSVs, the summary and non-empty PNGs for the eigenvalue baseline", "[evaluation][app][e2e]") {
  test::TempDir out;
  const std::string cmd = test::app_path("segmap-eval") + " --data " SEGMAP_DATASET_TINY
                          " --baseline eigen --set roc.negatives_per_positive=50 --out " + out.path().string();
  const auto r = test::run_command(cmd);
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  for (const char* f : {"roc.csv", "auc.csv", "kneighbours.csv", "reconstruction.csv", "semantics.csv", "summary.md"})
    CHECK(fs::file_size(out / f) > 0);
  const std::string auc = slurp(out / "auc.csv");
  CHECK_THAT(auc, Contains("descriptor,auc,positives,negatives\neigen,"));
  const double value = std::stod(auc.substr(auc.find("eigen,") + 6));
  WARN("eigenvalue baseline on the tiny drive: ROC AUC " << value);
  CHECK(value > 0.55);  // better than chance
  CHECK(value <= 1.0);
  CHECK_THAT(slurp(out / "summary.md"), Contains("| eigen | 8 |"));
  const auto kn = slurp(out / "kneighbours.csv");
  CHECK(std::count(kn.begin(), kn.end(), '\n') == 11);  // header + 10 bins
  if (fs::exists("/usr/bin/python3") && test::run_command("/usr/bin/python3 -c 'import matplotlib'").exit_code == 0) {
    for (const char* f : {"roc.png", "kneighbours.png", "kneighbours_box.png"}) {
      REQUIRE(fs::exists(out / f));
      CHECK(fs::file_size(out / f) > 10000);
    }
  } else {
    WARN("python3-matplotlib not installed: PNGs not checked");
  }
}

TEST_CASE("segmap-eval's eigen baseline is segmap-localize's eigen descriptor, value for value", "[evaluation][app][e2e]") {
  test::TempDir out;
  const auto r = test::run_command(test::app_path("segmap-eval") + " --data " SEGMAP_DATASET_TINY
                                   " --baseline eigen --set write_descriptors=true --set roc.negatives_per_positive=5 "
                                   "--out " + out.path().string());
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  // descriptors-eigen.npy: numpy format 1.0 (magic, version, u16 header length, header), float32 rows.
  const std::string npy = slurp(out / "descriptors-eigen.npy");
  REQUIRE(npy.size() > 10);
  const std::size_t header = std::uint8_t(npy[8]) | std::size_t(std::uint8_t(npy[9])) << 8;
  const auto data = dataset::read_hdf5(SEGMAP_DATASET_TINY);
  const auto describer = description::make_eigen_describer();
  REQUIRE(npy.size() == 10 + header + data.observations.size() * std::size_t(describer->dim()) * 4);
  std::size_t compared = 0;
  for (std::size_t i = 0; i < data.observations.size(); i += 7) {
    if (data.observations[i].points.size() < 3) continue;
    const auto col = describer->describe({&data.observations[i].points});
    for (int k = 0; k < describer->dim(); ++k) {
      float v;
      std::memcpy(&v, npy.data() + 10 + header + (i * std::size_t(describer->dim()) + std::size_t(k)) * 4, 4);
      CHECK(v == col(k, 0));
    }
    ++compared;
  }
  CHECK(compared > 10);
}

TEST_CASE("segmap-eval without a plotting library keeps the CSVs and says why", "[evaluation][app][e2e]") {
  test::TempDir out;
  const auto r = test::run_command("SEGMAP_PYTHON=/nonexistent/python3 " + test::app_path("segmap-eval") +
                                   " --data " SEGMAP_DATASET_TINY " --baseline eigen --set roc.negatives_per_positive=5 --out " +
                                   out.path().string());
  INFO(r.output);
  CHECK(r.exit_code == 0);
  CHECK_THAT(r.output, Contains("warning: plots not made") && Contains("python3-matplotlib"));
  CHECK(fs::file_size(out / "roc.csv") > 0);
  CHECK_FALSE(fs::exists(out / "roc.png"));
}

TEST_CASE("segmap-eval rejects bad arguments with one clear line", "[evaluation][app][e2e]") {
  const std::string app = test::app_path("segmap-eval");
  auto r = test::run_command(app + " --data " SEGMAP_DATASET_TINY " --out /tmp/x");
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Contains("nothing to evaluate"));
  r = test::run_command(app + " --data /nonexistent.h5 --baseline eigen");
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Contains("/nonexistent.h5: no such file"));
  r = test::run_command(app + " --data " SEGMAP_DATASET_TINY " --model broken --out /tmp/x");
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Contains("expected NAME=FILE"));
  test::TempDir t;
  test::write_text(t / "bad.pt", "not a model");
  r = test::run_command(app + " --data " SEGMAP_DATASET_TINY " --model m=" + (t / "bad.pt").string() + " --out " +
                        (t / "o").string());
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Contains("bad.pt"));
}
