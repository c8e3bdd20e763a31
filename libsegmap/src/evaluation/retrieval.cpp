#include "segmap/evaluation/retrieval.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <set>

#include "segmap/common/error.hpp"

namespace segmap::evaluation {

using dataset::SegmentDataset;

namespace {
using TrackKey = std::pair<std::uint32_t, std::uint32_t>;  // (sequence, track)
TrackKey key_of(const dataset::SegmentObservation& o) { return {o.sequence, o.track}; }

// Tracks joined by correspondences: for each track, the complete observations of its partners.
std::map<TrackKey, std::set<std::uint32_t>> partners(const SegmentDataset& data) {
  std::map<TrackKey, std::set<std::uint32_t>> out;
  for (const auto& c : data.correspondences) {
    out[key_of(data.observations[c.a])].insert(c.b);
    out[key_of(data.observations[c.b])].insert(c.a);
  }
  return out;
}
}  // namespace

PairSet roc_pairs(const SegmentDataset& data, const RocPairConfig& cfg) {
  PairSet out;
  std::map<TrackKey, std::vector<std::uint32_t>> obs_of;
  for (std::uint32_t i = 0; i < data.observations.size(); ++i) obs_of[key_of(data.observations[i])].push_back(i);
  std::set<std::pair<TrackKey, TrackKey>> done;
  for (const auto& c : data.correspondences) {
    const TrackKey ta = key_of(data.observations[c.a]), tb = key_of(data.observations[c.b]);
    if (ta == tb || !done.insert({std::min(ta, tb), std::max(ta, tb)}).second) continue;
    for (auto i : obs_of[ta])
      for (auto j : obs_of[tb]) out.positives.emplace_back(i, j);
  }
  const std::size_t n = data.observations.size();
  const std::size_t want = std::min(out.positives.size() * cfg.negatives_per_positive, cfg.max_negatives);
  if (n < 2 || want == 0) return out;
  std::mt19937_64 rng(cfg.seed);
  std::uniform_int_distribution<std::uint32_t> pick(0, static_cast<std::uint32_t>(n - 1));
  const double d2 = cfg.min_negative_distance_m * cfg.min_negative_distance_m;
  std::size_t attempts = 0;
  const std::size_t max_attempts = 50 * want + 1000;
  while (out.negatives.size() < want && attempts++ < max_attempts) {
    const auto i = pick(rng), j = pick(rng);
    if (data.observations[i].sequence != data.observations[j].sequence) continue;  // unrelated frames
    if ((data.observations[i].centroid - data.observations[j].centroid).squaredNorm() <= d2) continue;
    out.negatives.emplace_back(i, j);
  }
  if (out.negatives.size() < want)
    throw Error("could only sample " + std::to_string(out.negatives.size()) + " of " + std::to_string(want) +
                " negative pairs farther apart than " + std::to_string(cfg.min_negative_distance_m) +
                " m: the dataset covers too small an area");
  return out;
}

std::vector<double> observation_completeness(const SegmentDataset& data) {
  std::map<TrackKey, std::size_t> final_size;
  for (auto i : data.last_observation_of_each()) final_size[key_of(data.observations[i])] = data.observations[i].points.size();
  std::vector<double> out(data.observations.size(), 0.0);
  for (std::size_t i = 0; i < out.size(); ++i) {
    const std::size_t fs = final_size.at(key_of(data.observations[i]));
    out[i] = fs ? double(data.observations[i].points.size()) / double(fs) : 0.0;
  }
  return out;
}

std::vector<double> pair_distances(const DescriptorMatrix& desc,
                                   const std::vector<std::pair<std::uint32_t, std::uint32_t>>& pairs) {
  std::vector<double> d(pairs.size());
  for (std::size_t k = 0; k < pairs.size(); ++k)
    d[k] = double((desc.col(pairs[k].first) - desc.col(pairs[k].second)).norm());
  return d;
}

RetrievalSetup retrieval_setup(const SegmentDataset& data) {
  RetrievalSetup s;
  s.database = data.last_observation_of_each();
  const auto completeness = observation_completeness(data);
  const auto part = partners(data);
  for (std::uint32_t i = 0; i < data.observations.size(); ++i) {
    const auto it = part.find(key_of(data.observations[i]));
    if (it == part.end()) continue;
    s.queries.push_back({i, {it->second.begin(), it->second.end()}, completeness[i]});
  }
  return s;
}

Eigen::MatrixXf squared_distances(const DescriptorMatrix& a, const DescriptorMatrix& b) {
  Eigen::MatrixXf d = -2.0f * (a.transpose() * b);
  d.colwise() += a.colwise().squaredNorm().transpose();
  d.rowwise() += b.colwise().squaredNorm();
  return d.cwiseMax(0.0f);
}

std::vector<std::size_t> retrieval_ranks(const SegmentDataset& data, const DescriptorMatrix& desc,
                                         const RetrievalSetup& setup, double min_time_gap_s) {
  if (desc.cols() != static_cast<Eigen::Index>(data.observations.size()))
    throw Error("retrieval_ranks: " + std::to_string(desc.cols()) + " descriptors for " +
                std::to_string(data.observations.size()) + " observations");
  DescriptorMatrix db(desc.rows(), static_cast<Eigen::Index>(setup.database.size()));
  for (std::size_t j = 0; j < setup.database.size(); ++j) db.col(Eigen::Index(j)) = desc.col(setup.database[j]);
  // Time of each track's complete observation: defines the visit.
  std::map<TrackKey, double> track_time;
  for (auto j : setup.database) track_time[key_of(data.observations[j])] = data.observations[j].time;

  std::vector<std::size_t> ranks(setup.queries.size());
  constexpr std::size_t kBatch = 256;
  for (std::size_t b0 = 0; b0 < setup.queries.size(); b0 += kBatch) {
    const std::size_t nb = std::min(kBatch, setup.queries.size() - b0);
    DescriptorMatrix q(desc.rows(), Eigen::Index(nb));
    for (std::size_t k = 0; k < nb; ++k) q.col(Eigen::Index(k)) = desc.col(setup.queries[b0 + k].observation);
    const Eigen::MatrixXf d = squared_distances(q, db);
    for (std::size_t k = 0; k < nb; ++k) {
      const auto& query = setup.queries[b0 + k];
      const auto& qo = data.observations[query.observation];
      const double t_query = track_time.at(key_of(qo));
      float best_target = std::numeric_limits<float>::infinity();
      for (std::size_t j = 0; j < setup.database.size(); ++j)
        if (std::binary_search(query.targets.begin(), query.targets.end(), setup.database[j]))
          best_target = std::min(best_target, d(Eigen::Index(k), Eigen::Index(j)));
      std::size_t closer = 0;
      for (std::size_t j = 0; j < setup.database.size(); ++j) {
        const auto& o = data.observations[setup.database[j]];
        if (o.sequence != qo.sequence || std::abs(o.time - t_query) <= min_time_gap_s) continue;  // own visit
        if (std::binary_search(query.targets.begin(), query.targets.end(), setup.database[j])) continue;
        closer += d(Eigen::Index(k), Eigen::Index(j)) < best_target;
      }
      // A non-finite distance to the target ranks last, never first (NaN compares as "not closer").
      ranks[b0 + k] = std::isfinite(best_target) ? closer + 1 : setup.database.size();
    }
  }
  return ranks;
}

BoxStats box_stats(std::vector<double> v) {
  BoxStats s;
  s.count = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  auto q = [&](double p) {  // linear interpolation between order statistics
    const double x = p * double(v.size() - 1);
    const auto i = static_cast<std::size_t>(std::floor(x));
    const double f = x - double(i);
    return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
  };
  s.median = q(0.5), s.q1 = q(0.25), s.q3 = q(0.75), s.p5 = q(0.05), s.p95 = q(0.95);
  double sum = 0;
  for (double x : v) sum += x;
  s.mean = sum / double(v.size());
  return s;
}

std::vector<BoxStats> ranks_by_completeness(const RetrievalSetup& setup, const std::vector<std::size_t>& ranks,
                                            std::size_t bins) {
  std::vector<std::vector<double>> per(bins);
  for (std::size_t k = 0; k < setup.queries.size(); ++k) {
    const double c = std::clamp(setup.queries[k].completeness, 0.0, 1.0);
    per[std::min(bins - 1, static_cast<std::size_t>(c * double(bins)))].push_back(double(ranks[k]));
  }
  std::vector<BoxStats> out;
  for (auto& v : per) out.push_back(box_stats(std::move(v)));
  return out;
}

}  // namespace segmap::evaluation
