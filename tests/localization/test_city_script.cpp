// experiments/city_scale.sh --quick: the city experiment end to end on three tiny simulated towns (maps
// built per town, merged with placements by segmap-map, every query drive localized against its own
// town's map and against the merged city, with the exact index and FAISS, and Scan Context over every
// town's map scans), checked from its report and its runs' own files.
#include <algorithm>
#include <set>
#include <sstream>

#include <catch2/catch.hpp>

#include "segmap/io/atomic_file.hpp"
#include "test_support.hpp"

using namespace segmap;
namespace fs = std::filesystem;

namespace {
std::vector<std::vector<std::string>> csv_rows(const fs::path& p) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(io::read_file(p));
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> cells;
    std::stringstream ls(line);
    for (std::string c; std::getline(ls, c, ',');) cells.push_back(c);
    rows.push_back(cells);
  }
  return rows;
}
}  // namespace

TEST_CASE("experiments/city_scale.sh --quick localizes the query drives of three towns in the right town",
          "[localization][script][city][e2e]") {
  test::TempDir tmp("segmap-city-script");
  const fs::path out = tmp / "city";
  const std::string cmd = std::string("SEGMAP_BUILD_DIR='") + SEGMAP_BINARY_DIR + "' '" + SEGMAP_SOURCE_DIR +
                          "/experiments/city_scale.sh' '" + out.string() + "' --quick --model ''";
  const auto r = test::run_command(cmd);
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  const std::string report = io::read_file(out / "report.md");
  INFO(report);
  CHECK(fs::exists(out / "city_recall.png"));
  CHECK(fs::exists(out / "city_time.png"));

  // One row per size, method and index: eigen exact at 1 and 3 towns, eigen FAISS at 3, Scan Context at both.
  const auto rows = csv_rows(out / "city.csv");
  REQUIRE(rows.size() >= 2);
  const auto& h = rows[0];
  auto col = [&](const std::string& name) {
    const auto it = std::find(h.begin(), h.end(), name);
    REQUIRE(it != h.end());
    return static_cast<std::size_t>(it - h.begin());
  };
  std::set<std::string> keys;
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const auto& row = rows[i];
    keys.insert(row[col("size")] + " " + row[col("method")] + " " + row[col("index")]);
    INFO(row[col("size")] << " " << row[col("method")] << " " << row[col("index")]);
    CHECK(row[col("runs")] == "6");  // three towns, two drives each
    CHECK(std::stoi(row[col("revisit_queries")]) > 100);
    // The right town: no localization lands in another town (they lie 2 km apart).
    CHECK(row[col("localized_elsewhere")] == "0");
    CHECK(row[col("non_finite_errors")] == "0");
  }
  CHECK(keys == std::set<std::string>{"1 eigen exact", "3 eigen exact", "3 eigen faiss", "1 scancontext brute force",
                                      "3 scancontext brute force"});
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const auto& row = rows[i];
    if (row[col("method")] != "eigen") continue;
    INFO(row[col("size")] << " " << row[col("index")]);
    // Segment maps localize most revisits of these tiny towns, precisely, also against the merged city.
    CHECK(std::stod(row[col("recall_revisit")]) > 0.5);
    CHECK(std::stod(row[col("precision_3m")]) > 0.95);
    CHECK(std::stod(row[col("scan_retrieval_k64")]) >= std::stod(row[col("scan_retrieval_k8")]));
    CHECK(std::stod(row[col("median_query_ms")]) > 0.0);
  }
  // The merged city holds every town's segments (segmap-map info on the merged map).
  const auto info = test::run_command(std::string(SEGMAP_BINARY_DIR) + "/bin/segmap-map info '" +
                                      (out / "maps" / "city3-eigen.map").string() + "'");
  INFO(info.output);
  REQUIRE(info.exit_code == 0);
  CHECK(info.output.find("segments:") != std::string::npos);
}
