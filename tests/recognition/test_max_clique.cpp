// Exact maximum clique against brute-force enumeration of all vertex subsets.
#include <random>

#include <catch2/catch.hpp>

#include "segmap/recognition/max_clique.hpp"

using namespace segmap::recognition;

namespace {
std::size_t brute_force_clique_size(const std::vector<std::vector<bool>>& adj) {
  const std::size_t n = adj.size();
  std::size_t best = 0;
  for (std::uint32_t mask = 0; mask < (1u << n); ++mask) {
    const auto size = static_cast<std::size_t>(__builtin_popcount(mask));
    if (size <= best) continue;
    bool ok = true;
    for (std::size_t a = 0; a < n && ok; ++a)
      if (mask >> a & 1u)
        for (std::size_t b = a + 1; b < n && ok; ++b)
          if ((mask >> b & 1u) && !adj[a][b]) ok = false;
    if (ok) best = size;
  }
  return best;
}
}  // namespace

TEST_CASE("maximum clique equals brute force on random small graphs", "[localization][clique]") {
  std::mt19937 rng(42);
  for (int trial = 0; trial < 300; ++trial) {
    const std::size_t n = 1 + rng() % 16;
    const double p = std::uniform_real_distribution<double>(0.1, 0.95)(rng);
    std::vector<std::vector<bool>> adj(n, std::vector<bool>(n, false));
    AdjacencyList g(n);
    for (std::size_t a = 0; a < n; ++a)
      for (std::size_t b = a + 1; b < n; ++b)
        if (std::bernoulli_distribution(p)(rng)) {
          adj[a][b] = adj[b][a] = true;
          g[a].push_back(static_cast<std::uint32_t>(b));
          g[b].push_back(static_cast<std::uint32_t>(a));
        }
    const auto clique = maximum_clique(g);
    INFO("trial " << trial << " n " << n << " p " << p);
    REQUIRE(clique.size() == brute_force_clique_size(adj));
    for (std::size_t a = 0; a < clique.size(); ++a)
      for (std::size_t b = a + 1; b < clique.size(); ++b) REQUIRE(adj[clique[a]][clique[b]]);
  }
}

TEST_CASE("maximum clique finds a planted clique in a large sparse graph", "[localization][clique]") {
  std::mt19937 rng(3);
  const std::size_t n = 3000;
  AdjacencyList g(n);
  std::vector<std::vector<bool>> seen;
  auto add = [&](std::uint32_t a, std::uint32_t b) {
    if (a == b) return;
    for (auto x : g[a])
      if (x == b) return;
    g[a].push_back(b);
    g[b].push_back(a);
  };
  for (int e = 0; e < 30000; ++e) add(rng() % n, rng() % n);
  std::vector<std::uint32_t> planted;
  for (std::uint32_t i = 0; i < 12; ++i) planted.push_back(100 + 37 * i);
  for (auto a : planted)
    for (auto b : planted) add(a, b);
  const auto clique = maximum_clique(g);
  CHECK(clique == planted);
  std::uint32_t k = 0;
  const auto order = degeneracy_ordering(g, &k);
  CHECK(order.size() == n);
  CHECK(k >= 11);
}

TEST_CASE("maximum clique edge cases", "[localization][clique]") {
  CHECK(maximum_clique({}).empty());
  CHECK(maximum_clique(AdjacencyList(5)).size() == 1);
  CHECK_THROWS(maximum_clique(AdjacencyList{{1}, {7}}));
}
