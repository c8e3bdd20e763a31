#include "segmap/recognition/geometric_verification.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

#include "segmap/common/error.hpp"
#include "segmap/recognition/max_clique.hpp"

namespace segmap::recognition {

namespace {
double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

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

  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t n = candidates.size();
  // Float copies in candidate order: the O(n^2) loop is memory bound.
  std::vector<Eigen::Vector3f> lc(n), mc(n);
  for (std::size_t i = 0; i < n; ++i) {
    lc[i] = local_centroids[candidates[i].local].cast<float>();
    mc[i] = map_centroids[candidates[i].map].cast<float>();
  }
  const auto r = static_cast<float>(config.resolution_m);
  AdjacencyList graph(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Candidate& ci = candidates[i];
    for (std::size_t j = i + 1; j < n; ++j) {
      const Candidate& cj = candidates[j];
      if (ci.local == cj.local || ci.map == cj.map) continue;
      const float dl = (lc[i] - lc[j]).norm();
      const float dm = (mc[i] - mc[j]).norm();
      if (std::abs(dl - dm) <= r) {
        graph[i].push_back(static_cast<std::uint32_t>(j));
        graph[j].push_back(static_cast<std::uint32_t>(i));
        ++out.edges;
      }
    }
  }
  out.graph_ms = ms_since(t0);

  const auto t1 = std::chrono::steady_clock::now();
  const std::vector<std::uint32_t> clique = maximum_clique(graph);
  out.clique_ms = ms_since(t1);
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
