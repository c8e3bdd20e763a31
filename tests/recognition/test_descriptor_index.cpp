// GEMM brute-force kNN against a plain loop over all entries.
#include <algorithm>
#include <random>

#include <catch2/catch.hpp>

#include "segmap/recognition/descriptor_index.hpp"

using namespace segmap::recognition;
using segmap::DescriptorMatrix;

namespace {
// These tests are of the float path (the oracle of the int8 storage: test_int8_descriptors.cpp).
DescriptorIndexConfig float_storage() {
  DescriptorIndexConfig c;
  c.descriptor_storage = "float";
  return c;
}

std::vector<Neighbor> loop_knn(const DescriptorMatrix& map, const Eigen::VectorXf& q, std::size_t k,
                               const std::vector<std::uint8_t>& allowed) {
  std::vector<Neighbor> all;
  for (Eigen::Index i = 0; i < map.cols(); ++i) {
    if (!allowed.empty() && !allowed[static_cast<std::size_t>(i)]) continue;
    all.push_back({static_cast<std::uint32_t>(i), (map.col(i) - q).norm()});
  }
  std::sort(all.begin(), all.end(), [](const Neighbor& a, const Neighbor& b) { return a.distance < b.distance; });
  all.resize(std::min(k, all.size()));
  return all;
}
}  // namespace

TEST_CASE("GEMM kNN equals the loop oracle, index 0 included", "[recognition][knn]") {
  std::mt19937 rng(7);
  std::normal_distribution<float> g;
  const int dim = 64;
  const int n = 1500;
  DescriptorMatrix map(dim, n);
  for (int i = 0; i < n; ++i)
    for (int d = 0; d < dim; ++d) map(d, i) = g(rng);
  DescriptorIndex index(map, float_storage());
  REQUIRE(index.size() == static_cast<std::size_t>(n));

  DescriptorMatrix queries(dim, 300);
  for (int j = 0; j < queries.cols(); ++j) {
    // Half the queries are perturbed copies of map entries, starting with entry 0.
    if (j % 2 == 0) queries.col(j) = map.col((j / 2 * 7) % n) + 0.01f * DescriptorMatrix::Random(dim, 1);
    else for (int d = 0; d < dim; ++d) queries(d, j) = g(rng);
  }
  std::vector<std::uint8_t> allowed(n, 1);
  for (int i = 1; i < n; i += 3) allowed[static_cast<std::size_t>(i)] = 0;

  for (const auto& mask : {std::vector<std::uint8_t>{}, allowed}) {
    const auto res = index.knn(queries, 25, mask, 64);
    REQUIRE(res.size() == 300);
    for (int j = 0; j < queries.cols(); ++j) {
      const auto want = loop_knn(map, queries.col(j), 25, mask);
      REQUIRE(res[static_cast<std::size_t>(j)].size() == want.size());
      for (std::size_t r = 0; r < want.size(); ++r) {
        CHECK(res[static_cast<std::size_t>(j)][r].distance == Approx(want[r].distance).margin(1e-3));
      }
      // The exact copy (within noise) is the first neighbour.
      const auto src = static_cast<std::size_t>((j / 2 * 7) % n);
      if (j % 2 == 0 && (mask.empty() || mask[src])) CHECK(res[static_cast<std::size_t>(j)][0].index == static_cast<std::uint32_t>((j / 2 * 7) % n));
    }
  }
  // Index 0 is retrievable (the original release's loop stopped before it).
  const auto r0 = index.knn(map.col(0), 1);
  REQUIRE(r0[0].size() == 1);
  CHECK(r0[0][0].index == 0);
}

TEST_CASE("DescriptorIndex grows, and k beyond the map returns all", "[recognition][knn]") {
  DescriptorIndex index(4, float_storage());
  CHECK(index.knn(DescriptorMatrix::Zero(4, 1), 3)[0].empty());
  for (int i = 0; i < 100; ++i) index.add(Eigen::VectorXf::Constant(4, float(i)));
  const auto r = index.knn(DescriptorMatrix::Constant(4, 1, 50.2f), 200);
  REQUIRE(r[0].size() == 100);
  CHECK(r[0][0].index == 50);
  CHECK(r[0][1].index == 51);
  CHECK_THROWS(index.add(Eigen::VectorXf::Zero(3)));
}

TEST_CASE("kNN selection equals sorting every candidate, ties by index, bit for bit", "[recognition][knn]") {
  // The oracle: every candidate's squared distance as the index computes it, sorted in full.
  std::mt19937 rng(23);
  std::uniform_int_distribution<int> level(-3, 3);
  const int dim = 8, n = 2000;
  DescriptorMatrix map(dim, n);
  for (int i = 0; i < n; ++i)
    for (int d = 0; d < dim; ++d) map(d, i) = float(level(rng));  // coarse values: many exact ties
  const DescriptorMatrix q = map.leftCols(30) + DescriptorMatrix::Constant(dim, 30, 0.5f);
  const DescriptorIndex index(map, float_storage());
  std::vector<std::uint8_t> allowed(n, 1);
  for (int i = 0; i < n; i += 5) allowed[static_cast<std::size_t>(i)] = 0;
  for (std::size_t k : {std::size_t(1), std::size_t(64), std::size_t(n)}) {
    const auto got = index.knn(q, k, allowed, 7);
    const Eigen::MatrixXf dots = map.transpose() * q;
    for (int j = 0; j < q.cols(); ++j) {
      const float qn = q.col(j).squaredNorm();
      std::vector<Neighbor> all;
      for (int i = 0; i < n; ++i)
        if (allowed[static_cast<std::size_t>(i)])
          all.push_back({static_cast<std::uint32_t>(i), std::max(0.f, qn + map.col(i).squaredNorm() - 2.f * dots(i, j))});
      std::sort(all.begin(), all.end(), [](const Neighbor& a, const Neighbor& b) {
        return a.distance < b.distance || (a.distance == b.distance && a.index < b.index);
      });
      all.resize(std::min(k, all.size()));
      REQUIRE(got[static_cast<std::size_t>(j)].size() == all.size());
      for (std::size_t r = 0; r < all.size(); ++r) {
        REQUIRE(got[static_cast<std::size_t>(j)][r].index == all[r].index);
        REQUIRE(got[static_cast<std::size_t>(j)][r].distance == std::sqrt(all[r].distance));
      }
    }
  }
}
