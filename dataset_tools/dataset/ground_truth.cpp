#include "ground_truth.hpp"

#include <algorithm>
#include <atomic>
#include <exception>
#include <map>
#include <numeric>
#include <random>
#include <set>
#include <thread>

#include "convex_polytope.hpp"

namespace segmap::tools {

using dataset::SegmentDataset;
using dataset::Split;

namespace {

std::vector<Eigen::Vector3d> world_points_d(const dataset::SegmentObservation& o) {
  std::vector<Eigen::Vector3d> out;
  out.reserve(o.points.size());
  for (const auto& p : o.points) out.push_back(o.T_world_local * p.cast<double>());
  return out;
}

struct UnionFind {
  std::vector<std::size_t> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  std::size_t find(std::size_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void join(std::size_t a, std::size_t b) {
    a = find(a), b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};

// Runs f(0), ..., f(n - 1) on up to hardware_concurrency threads (items taken in turn from a
// counter); the first exception is rethrown. f must only write what item i owns.
template <class F>
void for_each_index(std::size_t n, const F& f) {
  const std::size_t threads = std::min<std::size_t>(std::max(1u, std::thread::hardware_concurrency()), 8);
  std::atomic<std::size_t> next{0};
  std::exception_ptr error;
  std::atomic<bool> failed{false};
  auto work = [&] {
    for (std::size_t i; !failed && (i = next++) < n;) try {
        f(i);
      } catch (...) {
        if (!failed.exchange(true)) error = std::current_exception();
      }
  };
  std::vector<std::thread> pool;
  for (std::size_t t = 1; t < std::min(threads, n); ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

// Deterministic pseudo-random number in [0, 1) from a seed and a key.
double hash_unit(std::uint64_t seed, std::uint64_t key) {
  std::uint64_t x = seed * 0x9E3779B97F4A7C15ull + key + 0x632BE59BD9B4E019ull;
  x ^= x >> 30, x *= 0xBF58476D1CE4E5B9ull, x ^= x >> 27, x *= 0x94D049BB133111EBull, x ^= x >> 31;
  return double(x >> 11) / double(1ull << 53);
}

}  // namespace

std::vector<CandidatePair> candidate_pairs(const SegmentDataset& data, const CorrespondenceConfig& cfg) {
  const auto last = data.last_observation_of_each();
  // Sort-and-sweep along x: every pair within the distance is within it along x.
  std::vector<std::uint32_t> order = last;
  std::sort(order.begin(), order.end(), [&](std::uint32_t i, std::uint32_t j) {
    return data.observations[i].centroid.x() < data.observations[j].centroid.x();
  });
  const double r = cfg.max_centroid_distance_m;
  std::vector<CandidatePair> pairs;
  for (std::size_t i = 0; i < order.size(); ++i) {
    const auto& oi = data.observations[order[i]];
    for (std::size_t j = i + 1; j < order.size(); ++j) {
      const auto& oj = data.observations[order[j]];
      if (oj.centroid.x() - oi.centroid.x() > r) break;
      if (oi.sequence != oj.sequence) continue;  // different sequences have unrelated world frames
      const double d = (oi.centroid - oj.centroid).norm();
      if (d > r || std::abs(oi.time - oj.time) <= cfg.min_time_gap_s) continue;
      pairs.push_back({std::min(order[i], order[j]), std::max(order[i], order[j]), d, 0.0});
    }
  }
  std::sort(pairs.begin(), pairs.end(), [](const CandidatePair& x, const CandidatePair& y) {
    return std::tie(x.a, x.b) < std::tie(y.a, y.b);
  });
  // Hulls once per observation involved, then the Jaccard index of each pair: every item is
  // independent, so they run in parallel and the result does not depend on the thread count.
  std::vector<std::uint32_t> involved;
  for (const auto& p : pairs) involved.insert(involved.end(), {p.a, p.b});
  std::sort(involved.begin(), involved.end());
  involved.erase(std::unique(involved.begin(), involved.end()), involved.end());
  std::vector<ConvexPolytope> hulls(involved.size());
  for_each_index(involved.size(),
                 [&](std::size_t k) { hulls[k] = convex_hull(world_points_d(data.observations[involved[k]])); });
  const auto hull_of = [&](std::uint32_t obs) -> const ConvexPolytope& {
    return hulls[static_cast<std::size_t>(std::lower_bound(involved.begin(), involved.end(), obs) - involved.begin())];
  };
  for_each_index(pairs.size(), [&](std::size_t i) { pairs[i].jaccard = jaccard_index(hull_of(pairs[i].a), hull_of(pairs[i].b)); });
  return pairs;
}

void select_correspondences(SegmentDataset& data, const std::vector<CandidatePair>& candidates,
                            const CorrespondenceConfig& cfg, const ClassConfig& classes) {
  data.correspondences.clear();
  for (const auto& c : candidates) {
    if (c.jaccard < cfg.min_jaccard) continue;
    const bool val = hash_unit(classes.seed, (std::uint64_t(c.a) << 32) | c.b) < classes.validation_fraction;
    data.correspondences.push_back({c.a, c.b, c.jaccard, c.centroid_distance, val ? Split::kValidation : Split::kTrain});
  }
}

void assign_classes(SegmentDataset& data, const ClassConfig& cfg) {
  const std::size_t n = data.observations.size();
  // Tracks, densely numbered in (sequence, track) order.
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::size_t> track_index;
  for (const auto& o : data.observations) track_index.emplace(std::make_pair(o.sequence, o.track), 0);
  std::size_t next = 0;
  for (auto& kv : track_index) kv.second = next++;
  auto tix = [&](std::uint32_t seq, std::uint32_t track) { return track_index.at({seq, track}); };

  UnionFind uf(track_index.size());
  for (const auto& m : data.merges) {
    auto a = track_index.find({m.sequence, m.from}), b = track_index.find({m.sequence, m.into});
    if (a != track_index.end() && b != track_index.end()) uf.join(a->second, b->second);
  }
  for (const auto& c : data.correspondences) {
    const auto &a = data.observations[c.a], &b = data.observations[c.b];
    uf.join(tix(a.sequence, a.track), tix(b.sequence, b.track));
  }

  // Completeness against the final (last) observation of the track.
  std::vector<std::size_t> final_size(track_index.size(), 0);
  for (auto i : data.last_observation_of_each()) {
    const auto& o = data.observations[i];
    final_size[tix(o.sequence, o.track)] = o.points.size();
  }
  std::vector<bool> eligible(n);
  std::map<std::size_t, std::size_t> members;  // component root -> eligible observations
  for (std::size_t i = 0; i < n; ++i) {
    const auto& o = data.observations[i];
    const std::size_t fs = final_size[tix(o.sequence, o.track)];
    eligible[i] = fs > 0 && double(o.points.size()) >= cfg.min_completeness * double(fs);
    if (eligible[i]) ++members[uf.find(tix(o.sequence, o.track))];
  }
  // Class ids in order of the component's root (smallest track index): deterministic.
  std::map<std::size_t, std::int32_t> class_of_root;
  for (const auto& kv : members)
    if (kv.second >= std::size_t(cfg.min_observations))
      class_of_root.emplace(kv.first, static_cast<std::int32_t>(class_of_root.size()));
  data.num_classes = static_cast<std::int32_t>(class_of_root.size());
  for (std::size_t i = 0; i < n; ++i) {
    auto& o = data.observations[i];
    o.class_id = -1;
    o.split = Split::kTrain;
    if (!eligible[i]) continue;
    const auto it = class_of_root.find(uf.find(tix(o.sequence, o.track)));
    if (it == class_of_root.end()) continue;
    o.class_id = it->second;
    // Validation takes a share of each class, so that validation accuracy is over known classes;
    // classes too small to spare one stay in training.
    if (members.at(it->first) >= 3 && hash_unit(cfg.seed ^ 0x5EEDull, i) < cfg.validation_fraction)
      o.split = Split::kValidation;
  }
}

std::vector<GroundTruthQuality> ground_truth_quality(const SegmentDataset& data,
                                                     const std::vector<CandidatePair>& candidates,
                                                     const std::vector<double>& thresholds) {
  std::vector<GroundTruthQuality> out;
  for (double t : thresholds) {
    GroundTruthQuality q;
    q.threshold = t;
    for (const auto& c : candidates) {
      const auto &a = data.observations[c.a], &b = data.observations[c.b];
      const bool same = a.instance != 0 && a.instance == b.instance;
      q.same_instance_candidates += same;
      if (c.jaccard >= t) {
        ++q.accepted;
        q.true_positives += same;
      }
    }
    out.push_back(q);
  }
  return out;
}

std::vector<SequenceStats> sequence_stats(const SegmentDataset& data) {
  std::vector<SequenceStats> out(data.sequences.size());
  std::vector<std::set<std::uint32_t>> tracks(out.size());
  std::vector<std::set<std::int32_t>> classes(out.size());
  for (std::size_t s = 0; s < out.size(); ++s) out[s].name = data.sequences[s].name;
  for (const auto& o : data.observations) {
    ++out[o.sequence].observations;
    tracks[o.sequence].insert(o.track);
    if (o.class_id >= 0) classes[o.sequence].insert(o.class_id);
  }
  for (const auto& c : data.correspondences) ++out[data.observations[c.a].sequence].correspondences;
  for (std::size_t s = 0; s < out.size(); ++s) out[s].tracks = tracks[s].size(), out[s].classes = classes[s].size();
  return out;
}

}  // namespace segmap::tools
