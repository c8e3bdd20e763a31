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
bool is_clique(const std::vector<std::vector<bool>>& adj, const std::vector<std::uint32_t>& c) {
  for (std::size_t a = 0; a < c.size(); ++a)
    for (std::size_t b = a + 1; b < c.size(); ++b)
      if (!adj[c[a]][c[b]]) return false;
  return true;
}

// G(n, p) as adjacency lists and a matrix.
AdjacencyList random_graph(std::size_t n, double p, std::mt19937& rng, std::vector<std::vector<bool>>& adj) {
  adj.assign(n, std::vector<bool>(n, false));
  AdjacencyList g(n);
  for (std::size_t a = 0; a < n; ++a)
    for (std::size_t b = a + 1; b < n; ++b)
      if (std::bernoulli_distribution(p)(rng)) {
        adj[a][b] = adj[b][a] = true;
        g[a].push_back(static_cast<std::uint32_t>(b));
        g[b].push_back(static_cast<std::uint32_t>(a));
      }
  return g;
}
}  // namespace

TEST_CASE("maximum clique equals brute force on random small graphs", "[recognition][clique]") {
  std::mt19937 rng(42);
  for (int trial = 0; trial < 300; ++trial) {
    const std::size_t n = 1 + rng() % 16;
    const double p = std::uniform_real_distribution<double>(0.1, 0.95)(rng);
    std::vector<std::vector<bool>> adj;
    const AdjacencyList g = random_graph(n, p, rng, adj);
    const auto clique = maximum_clique(g);
    INFO("trial " << trial << " n " << n << " p " << p);
    REQUIRE(clique.size() == brute_force_clique_size(adj));
    for (std::size_t a = 0; a < clique.size(); ++a)
      for (std::size_t b = a + 1; b < clique.size(); ++b) REQUIRE(adj[clique[a]][clique[b]]);
  }
}

TEST_CASE("maximum clique finds a planted clique in a large sparse graph", "[recognition][clique]") {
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

TEST_CASE("maximum clique edge cases", "[recognition][clique]") {
  CHECK(maximum_clique({}).empty());
  CHECK(maximum_clique(AdjacencyList(5)).size() == 1);
  CHECK_THROWS(maximum_clique(AdjacencyList{{1}, {7}}));
}


TEST_CASE("a node budget returns a valid clique, maximum whenever the search completed", "[recognition][clique]") {
  std::mt19937 rng(7);
  std::size_t stopped = 0, completed = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const std::size_t n = 1 + rng() % 16;
    const double p = std::uniform_real_distribution<double>(0.3, 0.95)(rng);
    std::vector<std::vector<bool>> adj;
    const AdjacencyList g = random_graph(n, p, rng, adj);
    const std::uint64_t budget = 1 + rng() % 6;
    CliqueSearchStats stats;
    const auto clique = maximum_clique(g, budget, &stats);
    const std::size_t exact = brute_force_clique_size(adj);
    INFO("trial " << trial << " n " << n << " p " << p << " budget " << budget);
    REQUIRE(!clique.empty());
    REQUIRE(std::is_sorted(clique.begin(), clique.end()));
    REQUIRE(is_clique(adj, clique));
    REQUIRE(clique.size() <= exact);
    REQUIRE(stats.nodes <= budget);
    if (stats.complete) {
      REQUIRE(clique.size() == exact);
      ++completed;
    } else {
      ++stopped;
    }
    // Without a budget: complete and maximum, and the node count is what a budget must exceed.
    CliqueSearchStats full;
    REQUIRE(maximum_clique(g, 0, &full).size() == exact);
    REQUIRE(full.complete);
    CHECK(stats.complete == (full.nodes <= budget));
  }
  // Both outcomes occur, so the test exercises both branches.
  CHECK(stopped > 20);
  CHECK(completed > 20);
}

TEST_CASE("a node budget bounds the search on a dense graph and is deterministic", "[recognition][clique]") {
  std::mt19937 rng(11);
  std::vector<std::vector<bool>> adj;
  // G(200, 0.9): the exact search visits far more than 2000 nodes.
  const AdjacencyList g = random_graph(200, 0.9, rng, adj);
  CliqueSearchStats a, b;
  const auto c1 = maximum_clique(g, 2000, &a);
  const auto c2 = maximum_clique(g, 2000, &b);
  CHECK_FALSE(a.complete);
  CHECK(a.nodes == 2000);
  CHECK(c1 == c2);
  CHECK(a.nodes == b.nodes);
  CHECK(is_clique(adj, c1));
  // Greedy alone finds a maximal clique of G(200, 0.9) well above a handful of vertices.
  CHECK(c1.size() >= 15);
  // A larger budget never returns a smaller clique here (it starts from the same greedy bound and
  // explores a superset of the nodes in the same order).
  CliqueSearchStats c;
  CHECK(maximum_clique(g, 20000, &c).size() >= c1.size());
}
