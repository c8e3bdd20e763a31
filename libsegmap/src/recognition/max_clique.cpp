#include "segmap/recognition/max_clique.hpp"

#include <algorithm>
#include <string>

#include "segmap/common/error.hpp"

namespace segmap::recognition {

namespace {

using Word = std::uint64_t;

struct Bitset {
  std::vector<Word> w;
  explicit Bitset(std::size_t n = 0) : w((n + 63) / 64, 0) {}
  void set(std::size_t i) { w[i >> 6] |= Word{1} << (i & 63); }
  void reset(std::size_t i) { w[i >> 6] &= ~(Word{1} << (i & 63)); }
  bool test(std::size_t i) const { return (w[i >> 6] >> (i & 63)) & 1u; }
  bool any() const {
    for (Word x : w)
      if (x) return true;
    return false;
  }
};

// Branch and bound over a small dense subproblem (Tomita's MCQ with colour bounds). Every call of
// expand() is one node of the search tree and draws on a budget shared by all subproblems; when it
// runs out the search stops and keeps the best clique found so far.
class DenseCliqueSearch {
 public:
  DenseCliqueSearch(std::vector<Bitset> adj, std::uint64_t& nodes, std::uint64_t max_nodes)
      : adj_(std::move(adj)), n_(adj_.size()), nodes_(nodes), max_nodes_(max_nodes) {}

  // Finds a clique larger than `lower` (size of the best known elsewhere); returns it, or empty.
  std::vector<std::uint32_t> run(std::size_t lower) {
    best_size_ = lower;
    best_.clear();
    Bitset p(n_);
    for (std::size_t i = 0; i < n_; ++i) p.set(i);
    current_.clear();
    expand(p);
    return best_;
  }
  /// The budget ran out during the last run(): its result may not be maximum.
  bool stopped() const { return stopped_; }

 private:
  // Greedy colouring of the candidate set: order[] by colour class, colour[] the bound.
  void colour_sort(const Bitset& p, std::vector<std::uint32_t>& order, std::vector<std::uint32_t>& colour) const {
    order.clear();
    colour.clear();
    Bitset uncoloured = p;
    std::uint32_t c = 0;
    while (uncoloured.any()) {
      ++c;
      Bitset q = uncoloured;
      for (std::size_t wi = 0; wi < q.w.size(); ++wi) {
        while (q.w[wi]) {
          const int bit = __builtin_ctzll(q.w[wi]);
          const std::size_t v = wi * 64 + static_cast<std::size_t>(bit);
          q.w[wi] &= q.w[wi] - 1;
          uncoloured.reset(v);
          order.push_back(static_cast<std::uint32_t>(v));
          colour.push_back(c);
          // Remove v's neighbours from this colour class.
          for (std::size_t k = wi; k < q.w.size(); ++k) q.w[k] &= ~adj_[v].w[k];
        }
      }
    }
  }

  void expand(Bitset p) {
    if (max_nodes_ != 0 && nodes_ >= max_nodes_) {
      stopped_ = true;
      return;
    }
    ++nodes_;
    std::vector<std::uint32_t> order, colour;
    colour_sort(p, order, colour);
    for (std::size_t idx = order.size(); idx-- > 0;) {
      if (stopped_ || current_.size() + colour[idx] <= best_size_) return;
      const std::uint32_t v = order[idx];
      current_.push_back(v);
      Bitset np(n_);
      bool any = false;
      for (std::size_t k = 0; k < p.w.size(); ++k) {
        np.w[k] = p.w[k] & adj_[v].w[k];
        any |= np.w[k] != 0;
      }
      if (any) {
        expand(np);
      }
      // current_ is a clique; with candidates left it extends, but when the budget stopped the
      // search below it, current_ itself is the best this branch can still offer.
      if ((!any || stopped_) && current_.size() > best_size_) {
        best_size_ = current_.size();
        best_ = current_;
      }
      current_.pop_back();
      p.reset(v);
    }
  }

  std::vector<Bitset> adj_;
  std::size_t n_;
  std::uint64_t& nodes_;
  std::uint64_t max_nodes_;
  bool stopped_ = false;
  std::size_t best_size_ = 0;
  std::vector<std::uint32_t> best_, current_;
};

void check_graph(const AdjacencyList& g) {
  const std::size_t n = g.size();
  for (std::size_t v = 0; v < n; ++v)
    for (std::uint32_t u : g[v]) {
      if (u >= n || u == v)
        throw InputError("maximum_clique: vertex " + std::to_string(v) + " has an invalid neighbour " +
                         std::to_string(u));
    }
}

}  // namespace

std::vector<std::uint32_t> degeneracy_ordering(const AdjacencyList& g, std::uint32_t* degeneracy) {
  const std::size_t n = g.size();
  std::vector<std::uint32_t> deg(n);
  std::uint32_t max_deg = 0;
  for (std::size_t v = 0; v < n; ++v) {
    deg[v] = static_cast<std::uint32_t>(g[v].size());
    max_deg = std::max(max_deg, deg[v]);
  }
  // Bucket queue by current degree (Matula & Beck), O(V + E).
  std::vector<std::vector<std::uint32_t>> buckets(max_deg + 1);
  for (std::size_t v = 0; v < n; ++v) buckets[deg[v]].push_back(static_cast<std::uint32_t>(v));
  std::vector<std::uint8_t> removed(n, 0);
  std::vector<std::uint32_t> order;
  order.reserve(n);
  std::uint32_t k = 0, d = 0;
  while (order.size() < n) {
    d = std::min(d, max_deg);
    while (d <= max_deg && buckets[d].empty()) ++d;
    const std::uint32_t v = buckets[d].back();
    buckets[d].pop_back();
    if (removed[v] || deg[v] != d) continue;  // stale entry
    removed[v] = 1;
    order.push_back(v);
    k = std::max(k, d);
    for (std::uint32_t u : g[v]) {
      if (removed[u]) continue;
      --deg[u];
      buckets[deg[u]].push_back(u);
    }
    if (d > 0) --d;
  }
  if (degeneracy) *degeneracy = k;
  return order;
}

std::vector<std::uint32_t> maximum_clique(const AdjacencyList& g) { return maximum_clique(g, 0, nullptr); }

std::vector<std::uint32_t> maximum_clique(const AdjacencyList& g, std::uint64_t max_nodes, CliqueSearchStats* stats) {
  check_graph(g);
  if (stats) *stats = CliqueSearchStats{};
  const std::size_t n = g.size();
  if (n == 0) return {};
  const std::vector<std::uint32_t> order = degeneracy_ordering(g, nullptr);
  std::vector<std::uint32_t> position(n);
  for (std::size_t i = 0; i < n; ++i) position[order[i]] = static_cast<std::uint32_t>(i);

  // A clique in which v comes first in the order lies in v and its later neighbours.
  std::vector<std::uint32_t> later;
  auto later_neighbours = [&](std::size_t i) {
    later.clear();
    for (std::uint32_t u : g[order[i]])
      if (position[u] > i) later.push_back(u);
  };

  // A greedy maximal clique from each vertex (densest core first, later neighbours added in descending
  // order position while they stay adjacent to every member so far), the largest kept: a lower bound for
  // the exact search, and its answer when the budget stops it first. Cheap: O(E * clique size).
  std::vector<std::uint32_t> greedy{order.front()};
  std::vector<std::uint32_t> stamp(n, 0), members;
  std::uint32_t tick = 0;
  for (std::size_t i = n; i-- > 0;) {
    later_neighbours(i);
    if (later.size() + 1 <= greedy.size()) continue;
    std::sort(later.begin(), later.end(),
              [&](std::uint32_t a, std::uint32_t b) { return position[a] > position[b]; });
    members.assign(1, order[i]);
    // `later` filtered in place to the vertices adjacent to every member.
    std::size_t alive = later.size();
    while (alive > 0 && members.size() + alive > greedy.size()) {
      const std::uint32_t u = later[0];
      members.push_back(u);
      ++tick;
      for (std::uint32_t w : g[u]) stamp[w] = tick;
      std::size_t kept = 0;
      for (std::size_t a = 1; a < alive; ++a)
        if (stamp[later[a]] == tick) later[kept++] = later[a];
      alive = kept;
    }
    if (alive == 0 && members.size() > greedy.size()) greedy = members;
  }

  // Exact search in degeneracy order. It only looks for cliques at least as large as the greedy one: the
  // branches that pruning removes hold none, so it returns the same maximum clique (the first in its
  // order: which of several equal ones is part of the localization results) as a search without the bound.
  const std::size_t floor = greedy.size() - 1;  // the exact search needs more than this
  std::vector<std::uint32_t> best;
  std::vector<std::int32_t> local_index(n, -1);
  std::uint64_t nodes = 0;
  bool stopped = false;
  for (std::size_t i = 0; i < n && !stopped; ++i) {
    const std::uint32_t v = order[i];
    later_neighbours(i);
    const std::size_t target = std::max(best.size(), floor);
    if (later.size() + 1 <= target) continue;  // cannot beat the best clique
    for (std::size_t a = 0; a < later.size(); ++a) local_index[later[a]] = static_cast<std::int32_t>(a);
    std::vector<Bitset> adj(later.size(), Bitset(later.size()));
    for (std::size_t a = 0; a < later.size(); ++a)
      for (std::uint32_t w : g[later[a]]) {
        const std::int32_t b = local_index[w];
        if (b >= 0) adj[a].set(static_cast<std::size_t>(b));
      }
    for (std::uint32_t u : later) local_index[u] = -1;
    DenseCliqueSearch search(std::move(adj), nodes, max_nodes);
    // A clique of the subproblem plus v must exceed target: the subproblem needs > target - 1.
    const std::vector<std::uint32_t> sub = search.run(target == 0 ? 0 : target - 1);
    stopped = search.stopped();
    if (!sub.empty() && sub.size() + 1 > target) {
      best.clear();
      best.push_back(v);
      for (std::uint32_t s : sub) best.push_back(later[s]);
    }
  }
  // Complete, the exact search found a clique at least as large as the greedy one; stopped, the larger wins.
  if (best.size() < greedy.size()) best = greedy;
  if (stats) {
    stats->nodes = nodes;
    stats->complete = !stopped;
  }
  // Symmetry check on the result only (a full check would cost as much as the search).
  for (std::size_t a = 0; a < best.size(); ++a)
    for (std::size_t b = a + 1; b < best.size(); ++b)
      if (std::find(g[best[b]].begin(), g[best[b]].end(), best[a]) == g[best[b]].end())
        throw InputError("maximum_clique: adjacency is not symmetric (vertex " + std::to_string(best[a]) +
                         " lists " + std::to_string(best[b]) + " but not the reverse)");
  std::sort(best.begin(), best.end());
  return best;
}

}  // namespace segmap::recognition
