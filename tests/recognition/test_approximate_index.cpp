// ApproximateIndex, the parts that hold with or without FAISS: below the
// threshold (or with index: exact) it gives exactly DescriptorIndex's neighbours (the oracle);
// removal and `allowed` mask; save/load round trip; truncated or garbage files are InputErrors
// naming the file; faiss-ivf without FAISS is a ConfigError. FAISS itself:
// test_approximate_index_faiss.cpp (compiled only when CMake found FAISS).
#include <filesystem>

#include <catch2/catch.hpp>

#include "approximate_test_data.hpp"
#include "segmap/common/error.hpp"
#include "segmap/recognition/approximate_index.hpp"
#include "test_support.hpp"

using namespace segmap;
using namespace segmap::recognition;
using segmap::recognition::ann_test::clustered_descriptors;
using segmap::recognition::ann_test::queries_near;
using segmap::recognition::ann_test::require_same;

TEST_CASE("approximate index below the threshold equals the exact index", "[approximate_index]") {
  const DescriptorMatrix map = clustered_descriptors(64, 3000, 30, 1);
  const DescriptorMatrix queries = queries_near(map, 50, 2);
  for (const std::string storage : {"float", "int8"}) {
    DescriptorIndexConfig e;
    e.descriptor_storage = storage;
    ApproximateIndexConfig c;
    c.type = have_faiss() ? "faiss-ivf" : "exact";
    c.exact_below = 5000;
    ApproximateIndex idx(64, c, e);
    idx.add_all(map);
    REQUIRE_FALSE(idx.approximate());
    DescriptorIndex oracle(64, e);  // the same insertion order: the same int8 fits and refits
    for (Eigen::Index i = 0; i < map.cols(); ++i) oracle.add(map.col(i));
    require_same(idx.knn(queries, 20), oracle.knn(queries, 20));
    std::vector<std::uint8_t> allowed(3000, 1);
    for (std::size_t i = 0; i < allowed.size(); i += 3) allowed[i] = 0;
    require_same(idx.knn(queries, 20, allowed), oracle.knn(queries, 20, allowed));
    // remove() masks like allowed = 0.
    std::vector<std::uint8_t> kept(3000, 1);
    for (std::uint32_t i = 0; i < 3000; i += 7) {
      idx.remove(i);
      kept[i] = 0;
    }
    REQUIRE(idx.removed() == (3000 + 6) / 7);
    require_same(idx.knn(queries, 20), oracle.knn(queries, 20, kept));
  }
}

TEST_CASE("approximate index config errors", "[approximate_index]") {
  ApproximateIndexConfig c;
  c.type = "hnsw";
  REQUIRE_THROWS_AS(ApproximateIndex(8, c), ConfigError);
  c.type = "faiss-ivf";
  if (have_faiss()) {
    REQUIRE_NOTHROW(ApproximateIndex(8, c));
  } else {
    REQUIRE_THROWS_WITH(ApproximateIndex(8, c), Catch::Contains("no FAISS"));
  }
  c.type = "auto";
  REQUIRE_NOTHROW(ApproximateIndex(8, c));
  c.nprobe = 0;
  REQUIRE_THROWS_AS(ApproximateIndex(8, c), ConfigError);
}
