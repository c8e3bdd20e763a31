#pragma once
// Exact maximum clique of an undirected graph.
//
// Vertices are visited in a degeneracy ordering (repeatedly remove a vertex of minimum
// degree); for each vertex v only its neighbours later in the order can join a clique
// in which v comes first, so each subproblem has at most `degeneracy` vertices. Each
// subproblem is solved by branch and bound with a greedy-colouring bound on bitsets,
// and skipped outright when it cannot beat the best clique found so far.
//
// The search is exponential in the worst case: a dense consistency graph of a few hundred
// vertices (repetitive structure matched against a large map) can take minutes. A node
// budget stops it and keeps the best clique found so far, or a greedy maximal clique (one from
// each vertex, the largest) when that is larger; the result is always a valid clique. The greedy
// clique is computed first and bounds the exact search, which then only looks for cliques at least
// as large: it returns the same clique as without the bound, in fewer nodes.

#include <cstdint>
#include <vector>

namespace segmap::recognition {

/// Undirected graph as adjacency lists (symmetric, no self loops, no duplicates).
using AdjacencyList = std::vector<std::vector<std::uint32_t>>;

/// Vertices in a degeneracy ordering, and the graph's degeneracy (max core number).
std::vector<std::uint32_t> degeneracy_ordering(const AdjacencyList& graph, std::uint32_t* degeneracy = nullptr);

/// The vertices of one maximum clique, ascending. Empty for an empty graph.
/// Throws InputError when the adjacency is not symmetric or names a missing vertex.
std::vector<std::uint32_t> maximum_clique(const AdjacencyList& graph);

struct CliqueSearchStats {
  std::uint64_t nodes = 0;  ///< branch-and-bound nodes visited
  bool complete = true;     ///< false: the budget stopped the search; the clique may not be maximum
};

/// As above, but visits at most `max_nodes` branch-and-bound nodes (0: no limit) and returns
/// the largest clique found by then. `stats` (optional) receives the nodes and whether the
/// search completed, i.e. whether the result is proven maximum.
std::vector<std::uint32_t> maximum_clique(const AdjacencyList& graph, std::uint64_t max_nodes,
                                          CliqueSearchStats* stats = nullptr);

}  // namespace segmap::recognition
