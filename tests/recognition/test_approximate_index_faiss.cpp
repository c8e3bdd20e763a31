// ApproximateIndex with FAISS (compiled only when CMake found FAISS): recall@k of the IVF-SQ8 index
// against the exact float oracle on clustered random data above a stated floor, masking, incremental
// insertion after training, save/load giving the same neighbours, a corrupt FAISS blob an InputError.
// Floors: recall@10 and @64 >= 0.95 (measured 0.977 and 0.992 with nlist 64, nprobe 8).
#include <fstream>
#include <set>

#include <catch2/catch.hpp>

#include "approximate_test_data.hpp"
#include "segmap/common/error.hpp"
#include "segmap/recognition/approximate_index.hpp"
#include "test_support.hpp"

using namespace segmap;
using namespace segmap::recognition;
using segmap::recognition::ann_test::clustered_descriptors;
using segmap::recognition::ann_test::queries_near;
using segmap::test::TempDir;

namespace {

DescriptorIndexConfig float_storage() {
  DescriptorIndexConfig e;
  e.descriptor_storage = "float";
  return e;
}

// Mean fraction of the oracle's k nearest (among allowed) that `got` found.
double recall(const std::vector<std::vector<Neighbor>>& got, const std::vector<std::vector<Neighbor>>& oracle) {
  double sum = 0;
  for (std::size_t q = 0; q < oracle.size(); ++q) {
    std::set<std::uint32_t> truth;
    for (const auto& n : oracle[q]) truth.insert(n.index);
    std::size_t hit = 0;
    for (const auto& n : got[q]) hit += truth.count(n.index);
    sum += double(hit) / double(truth.size());
  }
  return sum / double(oracle.size());
}

ApproximateIndexConfig ivf() {
  ApproximateIndexConfig c;
  c.index = "faiss-ivf";
  c.exact_below = 4000;
  c.nlist = 64;
  c.nprobe = 8;
  return c;
}

}  // namespace

TEST_CASE("FAISS IVF recall@k against the exact oracle", "[approximate_index][faiss]") {
  REQUIRE(have_faiss());
  const DescriptorMatrix map = clustered_descriptors(64, 20000, 200, 11);
  const DescriptorMatrix queries = queries_near(map, 200, 12);
  ApproximateIndex idx(64, ivf(), float_storage());
  // Incremental: one by one up to and past the threshold, then a block.
  for (Eigen::Index i = 0; i < 6000; ++i) idx.add(map.col(i));
  REQUIRE(idx.approximate());
  idx.add_all(DescriptorMatrix(map.rightCols(14000)));
  REQUIRE(idx.size() == 20000);
  const DescriptorIndex oracle(map, float_storage());
  const double r10 = recall(idx.knn(queries, 10), oracle.knn(queries, 10));
  const double r64 = recall(idx.knn(queries, 64), oracle.knn(queries, 64));
  INFO("recall@10 " << r10 << ", recall@64 " << r64);
  CHECK(r10 >= 0.95);  // measured 0.977
  CHECK(r64 >= 0.95);  // measured 0.992
  // Memory: SQ8 codes + ids, well under the float storage of 260 bytes an entry.
  CHECK(idx.memory_bytes() < std::size_t(20000) * 90);

  // Masks: allowed and removed entries are never returned, and recall holds among the allowed ones.
  std::vector<std::uint8_t> allowed(20000, 1);
  for (std::size_t i = 0; i < allowed.size(); i += 2) allowed[i] = 0;
  for (std::uint32_t i = 1; i < 20000; i += 10) idx.remove(i);
  std::vector<std::uint8_t> live = allowed;
  for (std::size_t i = 1; i < live.size(); i += 10) live[i] = 0;
  const auto got = idx.knn(queries, 10, allowed);
  for (const auto& r : got)
    for (const auto& n : r) REQUIRE(live[n.index]);
  CHECK(recall(got, oracle.knn(queries, 10, live)) >= 0.9);
}

TEST_CASE("FAISS IVF save/load gives the same neighbours; a corrupt blob is an error", "[approximate_index][faiss]") {
  TempDir dir("segmap-ann-faiss");
  const DescriptorMatrix map = clustered_descriptors(32, 8000, 50, 21);
  const DescriptorMatrix queries = queries_near(map, 40, 22);
  ApproximateIndex idx(32, ivf(), float_storage());
  idx.add_all(map);
  idx.remove(3);
  REQUIRE(idx.approximate());
  const std::string path = (dir / "ivf.ann").string();
  idx.save(path);
  const ApproximateIndex back = ApproximateIndex::load(path);
  REQUIRE(back.approximate());
  REQUIRE(back.removed() == 1);
  const auto a = idx.knn(queries, 16), b = back.knn(queries, 16);
  REQUIRE(a.size() == b.size());
  for (std::size_t q = 0; q < a.size(); ++q) {
    REQUIRE(a[q].size() == b[q].size());
    for (std::size_t j = 0; j < a[q].size(); ++j) REQUIRE(a[q][j].index == b[q][j].index);
  }
  // Same seed, same data: the same lists and neighbours.
  ApproximateIndex again(32, ivf(), float_storage());
  again.add_all(map);
  again.remove(3);
  const auto c = again.knn(queries, 16);
  for (std::size_t q = 0; q < a.size(); ++q) {
    REQUIRE(a[q].size() == c[q].size());
    for (std::size_t j = 0; j < a[q].size(); ++j) REQUIRE(a[q][j].index == c[q][j].index);
  }
  // Added after load: continues with the next id.
  ApproximateIndex more = ApproximateIndex::load(path);
  REQUIRE(more.add(map.col(0)) == 8000);

  std::ifstream f(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const std::string cut = (dir / "cut.ann").string();
  std::ofstream(cut, std::ios::binary) << bytes.substr(0, bytes.size() * 3 / 4);
  REQUIRE_THROWS_WITH(ApproximateIndex::load(cut), Catch::Contains(cut));

  // A blob FAISS does not recognise (another index type or version) behind a valid checksum:
  // FAISS's own error, as an InputError naming the file. The blob starts after the 51-byte header,
  // the entry count, one flag an entry, the FAISS flag and the blob length.
  std::string other = bytes;
  const std::size_t blob = 51 + 8 + 8000 + 1 + 8;
  REQUIRE(other.size() > blob + 4 + 8);
  other.replace(blob, 4, "XXXX");
  std::uint64_t h = 1469598103934665603ull;
  for (std::size_t i = 0; i < other.size() - 8; ++i)
    h = (h ^ std::uint8_t(other[i])) * 1099511628211ull;
  other.replace(other.size() - 8, 8, std::string(reinterpret_cast<const char*>(&h), 8));
  const std::string foreign = (dir / "foreign.ann").string();
  std::ofstream(foreign, std::ios::binary) << other;
  REQUIRE_THROWS_AS(ApproximateIndex::load(foreign), InputError);
  REQUIRE_THROWS_WITH(ApproximateIndex::load(foreign), Catch::Contains(foreign) && Catch::Contains("FAISS"));
}
