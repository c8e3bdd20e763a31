#pragma once
// Clustered random descriptors for the approximate-index tests: `clusters` Gaussian centres
// (sigma 1), members at sigma 0.3 around them.
#include <random>
#include <vector>

#include <catch2/catch.hpp>

#include "segmap/recognition/descriptor_index.hpp"

namespace segmap::recognition::ann_test {

inline DescriptorMatrix clustered_descriptors(int dim, int n, int clusters, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> g(0.f, 1.f), s(0.f, 0.3f);
  DescriptorMatrix centres(dim, clusters);
  for (int i = 0; i < clusters; ++i)
    for (int d = 0; d < dim; ++d) centres(d, i) = g(rng);
  std::uniform_int_distribution<int> pick(0, clusters - 1);
  DescriptorMatrix m(dim, n);
  for (int i = 0; i < n; ++i) {
    const int c = pick(rng);
    for (int d = 0; d < dim; ++d) m(d, i) = centres(d, c) + s(rng);
  }
  return m;
}

/// `n` queries: random columns of `map` moved by sigma 0.3 in every dimension (a re-observed segment).
inline DescriptorMatrix queries_near(const DescriptorMatrix& map, int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> s(0.f, 0.3f);
  std::uniform_int_distribution<Eigen::Index> pick(0, map.cols() - 1);
  DescriptorMatrix q(map.rows(), n);
  for (int i = 0; i < n; ++i) {
    const Eigen::Index c = pick(rng);
    for (Eigen::Index d = 0; d < map.rows(); ++d) q(d, i) = map(d, c) + s(rng);
  }
  return q;
}

/// The same neighbours at the same distances, query for query (bit for bit).
inline void require_same(const std::vector<std::vector<Neighbor>>& a, const std::vector<std::vector<Neighbor>>& b) {
  REQUIRE(a.size() == b.size());
  for (std::size_t q = 0; q < a.size(); ++q) {
    REQUIRE(a[q].size() == b[q].size());
    for (std::size_t j = 0; j < a[q].size(); ++j) {
      REQUIRE(a[q][j].index == b[q][j].index);
      REQUIRE(a[q][j].distance == b[q][j].distance);
    }
  }
}

}  // namespace segmap::recognition::ann_test
