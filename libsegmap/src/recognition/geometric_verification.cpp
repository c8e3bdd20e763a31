#include "segmap/recognition/geometric_verification.hpp"
#include "segmap/common/timing.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

#include "segmap/common/error.hpp"
#include "segmap/recognition/max_clique.hpp"

namespace segmap::recognition {

Verification verify_candidates(const Point3List& local_centroids, const Point3List& map_centroids,
                               std::vector<Candidate> candidates, const GeometricVerificationConfig& config) {
  Verification out;
  for (const Candidate& c : candidates)
    if (c.local >= local_centroids.size() || c.map >= map_centroids.size())
      throw InputError("verify_candidates: candidate " + std::to_string(c.local) + " -> " +
                       std::to_string(c.map) + " is out of range (" + std::to_string(local_centroids.size()) +
                       " local, " + std::to_string(map_centroids.size()) + " map centroids)");
  if (candidates.size() > config.max_candidates) {
    std::stable_sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) {
      return a.descriptor_distance < b.descriptor_distance;
    });
    candidates.resize(config.max_candidates);
  }
  out.candidates = candidates.size();
  if (candidates.size() < static_cast<std::size_t>(config.min_consistent)) return out;

  const auto t0 = Clock::now();
  // Candidates grouped by local segment: within a pair of groups the local distance is one
  // number, so the test becomes (d_l - r)^2 <= |m_a - m_b|^2 <= (d_l + r)^2 on squared map
  // distances, a branch-light loop over structure-of-arrays floats that the compiler vectorises.
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const Candidate& a, const Candidate& b) { return a.local < b.local; });
  const std::size_t n = candidates.size();
  std::vector<float> mx(n), my(n), mz(n);
  std::vector<std::uint32_t> mid(n);
  std::vector<std::size_t> group_begin;  // start of each local segment's run
  std::vector<std::uint32_t> group_local;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d& m = map_centroids[candidates[i].map];
    mx[i] = static_cast<float>(m.x());
    my[i] = static_cast<float>(m.y());
    mz[i] = static_cast<float>(m.z());
    mid[i] = candidates[i].map;
    if (i == 0 || candidates[i].local != candidates[i - 1].local) {
      group_begin.push_back(i);
      group_local.push_back(candidates[i].local);
    }
  }
  group_begin.push_back(n);
  const auto r = static_cast<float>(config.resolution_m);
  AdjacencyList graph(n);
  std::vector<std::uint8_t> hit(n);
  const std::size_t ng = group_local.size();
  for (std::size_t gi = 0; gi < ng; ++gi) {
    const Eigen::Vector3d& li = local_centroids[group_local[gi]];
    for (std::size_t i = group_begin[gi]; i < group_begin[gi + 1]; ++i) {
      const float xi = mx[i], yi = my[i], zi = mz[i];
      const std::uint32_t mi = mid[i];
      for (std::size_t gj = gi + 1; gj < ng; ++gj) {
        const auto dl = static_cast<float>((local_centroids[group_local[gj]] - li).norm());
        const float lo = std::max(0.f, dl - r), hi = dl + r;
        const float lo2 = lo * lo, hi2 = hi * hi;
        const std::size_t j0 = group_begin[gj], j1 = group_begin[gj + 1];
        for (std::size_t j = j0; j < j1; ++j) {
          const float dx = mx[j] - xi, dy = my[j] - yi, dz = mz[j] - zi;
          const float d2 = dx * dx + dy * dy + dz * dz;
          hit[j] = static_cast<std::uint8_t>((d2 >= lo2) & (d2 <= hi2) & (mid[j] != mi));
        }
        for (std::size_t j = j0; j < j1; ++j)
          if (hit[j]) {
            graph[i].push_back(static_cast<std::uint32_t>(j));
            graph[j].push_back(static_cast<std::uint32_t>(i));
            ++out.edges;
          }
      }
    }
  }
  out.graph_ms = ms_since(t0);

  const auto t1 = Clock::now();
  CliqueSearchStats search;
  const std::vector<std::uint32_t> clique = maximum_clique(graph, config.max_clique_nodes, &search);
  out.clique_ms = ms_since(t1);
  out.clique_nodes = search.nodes;
  out.clique_complete = search.complete;
  out.clique_size = clique.size();
  if (clique.size() < static_cast<std::size_t>(config.min_consistent)) return out;

  Point3List src, dst;
  for (std::uint32_t v : clique) {
    out.inliers.push_back(candidates[v]);
    src.push_back(local_centroids[candidates[v].local]);
    dst.push_back(map_centroids[candidates[v].map]);
  }
  out.T_map_local = estimate_rigid_transform(src, dst);
  out.rms_m = rms_residual(out.T_map_local, src, dst);
  out.accepted = true;
  return out;
}

}  // namespace segmap::recognition
