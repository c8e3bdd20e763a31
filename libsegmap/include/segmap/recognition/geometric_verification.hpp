#pragma once
// Geometric verification of candidate segment correspondences.
//
// Two candidates (local i -> map a) and (local j -> map b) are consistent when the
// distance between the local centroids and the distance between the map centroids
// differ by at most `resolution_m`. The largest set of pairwise consistent candidates
// (an exact maximum clique of this consistency graph) is accepted when it has at least
// `min_consistent` members (when the search's node budget runs out, the largest clique found
// so far); the 6-DoF transform is then the least-squares fit of all
// its centroid pairs (Umeyama).

#include <cstdint>
#include <vector>

#include "segmap/common/types.hpp"
#include "segmap/recognition/rigid_transform.hpp"

namespace segmap::recognition {

struct GeometricVerificationConfig {
  double resolution_m = 0.4;
  int min_consistent = 7;
  std::size_t max_candidates = 20000;
  std::uint64_t max_clique_nodes = 200000;

  template <class V>
  void visit(V& v) {
    v.field("resolution_m", resolution_m,
            "Two correspondences are consistent when their local and map centroid distances differ by "
            "at most this [m] (paper and original: 0.4).",
            {0.01, 100.0});
    v.field("min_consistent", min_consistent,
            "Geometrically consistent correspondences needed to accept a localization (paper: 7).", {3, 10000});
    v.field("max_candidates", max_candidates,
            "At most this many candidates (best descriptor distances first) enter the consistency graph, "
            "which costs O(n^2).",
            {3, 10000000});
    v.field("max_clique_nodes", max_clique_nodes,
            "Node budget of the exact maximum clique search (0: none). A dense consistency graph can make "
            "the exact search take minutes; when the budget runs out the best clique found so far is used "
            "and counted (summary.yaml: verification.clique_budget_hits; docs/localization.md, "
            "\"Library (libsegmap)\").",
            {0.0, 1e12});
  }
};

/// A candidate correspondence: local segment -> map segment.
struct Candidate {
  std::uint32_t local = 0;
  std::uint32_t map = 0;
  float descriptor_distance = 0.f;
};

struct Verification {
  bool accepted = false;
  Pose T_map_local = Pose::Identity();  ///< map centroid ~ T_map_local * local centroid
  std::vector<Candidate> inliers;       ///< the maximum clique (when accepted)
  std::size_t clique_size = 0;          ///< also when rejected
  std::size_t candidates = 0;           ///< that entered the graph
  std::size_t edges = 0;
  double rms_m = 0.0;                   ///< centroid residual of the fit
  double graph_ms = 0.0, clique_ms = 0.0;
  std::uint64_t clique_nodes = 0;       ///< branch-and-bound nodes of the clique search
  bool clique_complete = true;          ///< false: the node budget stopped it (best found so far used)
};

/// Verifies `candidates` whose `local` index `local_centroids` and `map` index `map_centroids`.
/// Two candidates that share a local or a map segment are never consistent.
/// Throws InputError on an index out of range.
Verification verify_candidates(const Point3List& local_centroids, const Point3List& map_centroids,
                               std::vector<Candidate> candidates, const GeometricVerificationConfig& config);

}  // namespace segmap::recognition
