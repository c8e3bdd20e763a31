// The retrieval protocol on a hand-built dataset, against brute force.

#include <algorithm>
#include <limits>
#include <random>

#include <catch2/catch.hpp>

#include "segmap/evaluation/retrieval.hpp"

using namespace segmap;
using namespace segmap::evaluation;
using dataset::SegmentDataset;

namespace {
// 30 objects on a 10 m grid, each seen in two visits (tracks k and 100+k, at t=10 s and
// t=200 s) with 3 growing observations per visit; objects 0..9 correspond.
SegmentDataset grid_dataset() {
  SegmentDataset d;
  d.sequences = {{"00", "sim"}};
  for (std::uint32_t k = 0; k < 30; ++k)
    for (int visit = 0; visit < 2; ++visit)
      for (int s = 0; s < 3; ++s) {
        dataset::SegmentObservation o;
        o.track = k + 100 * visit;
        o.scan = 10 * k + s + 1000 * visit;
        o.time = visit ? 200.0 + s : 10.0 + s;
        o.centroid = Eigen::Vector3d(10.0 * (k % 6), 10.0 * (k / 6), 0);
        o.points.assign(10 + 10 * s, Eigen::Vector3f::Zero());
        d.observations.push_back(o);
      }
  for (std::uint32_t k = 0; k < 10; ++k) {
    const std::uint32_t a = 6 * k + 2, b = 6 * k + 5;  // last observations of both visits
    d.correspondences.push_back({a, b, 0.5, 0.1, dataset::Split::kTrain});
  }
  return d;
}
}  // namespace

TEST_CASE("ROC positives are all observation pairs of corresponding tracks, negatives are far apart",
          "[evaluation]") {
  const auto d = grid_dataset();
  RocPairConfig cfg;
  cfg.negatives_per_positive = 5;
  const auto pairs = roc_pairs(d, cfg);
  CHECK(pairs.positives.size() == 10 * 3 * 3);
  CHECK(pairs.negatives.size() == 5 * pairs.positives.size());
  for (auto [i, j] : pairs.negatives)
    CHECK((d.observations[i].centroid - d.observations[j].centroid).norm() > cfg.min_negative_distance_m);
  for (auto [i, j] : pairs.positives) CHECK(d.observations[i].centroid == d.observations[j].centroid);
  const auto again = roc_pairs(d, cfg);
  CHECK(again.negatives == pairs.negatives);  // seeded
  // The cap on the total: the same stream of samples, cut at max_negatives; positives are all kept.
  cfg.max_negatives = 100;
  const auto capped = roc_pairs(d, cfg);
  CHECK(capped.positives == pairs.positives);
  REQUIRE(capped.negatives.size() == 100);
  CHECK(std::equal(capped.negatives.begin(), capped.negatives.end(), pairs.negatives.begin()));
  cfg.max_negatives = 50000000;
  cfg.min_negative_distance_m = 1e4;
  CHECK_THROWS_WITH(roc_pairs(d, cfg), Catch::Matchers::Contains("too small an area"));
}

TEST_CASE("retrieval ranks agree with a brute-force sort of the other visits' complete segments",
          "[evaluation]") {
  const auto d = grid_dataset();
  std::mt19937 rng(9);
  std::normal_distribution<float> g(0, 1);
  DescriptorMatrix desc(8, d.observations.size());  // a column per observation
  for (Eigen::Index i = 0; i < desc.cols(); ++i)
    for (Eigen::Index j = 0; j < desc.rows(); ++j) desc(j, i) = g(rng);
  const auto setup = retrieval_setup(d);
  REQUIRE(setup.queries.size() == 10 * 2 * 3);
  REQUIRE(setup.database.size() == 60);
  const auto ranks = retrieval_ranks(d, desc, setup, 30.0);
  for (std::size_t k = 0; k < setup.queries.size(); ++k) {
    const auto& q = setup.queries[k];
    const auto& qo = d.observations[q.observation];
    // Brute force: sort the other visit's complete observations by distance, find the target.
    std::vector<std::pair<float, std::uint32_t>> cands;
    for (auto j : setup.database)
      if (std::abs(d.observations[j].time - (qo.time >= 200 ? 202.0 : 12.0)) > 30.0)
        cands.emplace_back((desc.col(q.observation) - desc.col(j)).squaredNorm(), j);
    std::sort(cands.begin(), cands.end());
    std::size_t pos = 0;
    while (cands[pos].second != q.targets[0]) ++pos;
    CHECK(ranks[k] == pos + 1);
    CHECK(q.completeness == Approx(double(qo.points.size()) / 30.0));
  }
  // Perfect descriptors (the object index) retrieve everything at rank 1.
  DescriptorMatrix perfect(1, d.observations.size());
  for (Eigen::Index i = 0; i < perfect.cols(); ++i) perfect(0, i) = float(d.observations[i].track % 100);
  for (auto r : retrieval_ranks(d, perfect, setup, 30.0)) CHECK(r == 1);
  // A NaN descriptor ranks last, never first: the queries of that observation, and every query whose
  // only target it is.
  const std::uint32_t broken = setup.queries[0].targets[0];
  perfect(0, broken) = std::numeric_limits<float>::quiet_NaN();
  const auto nan_ranks = retrieval_ranks(d, perfect, setup, 30.0);
  std::size_t worst = 0;
  for (std::size_t k = 0; k < setup.queries.size(); ++k) {
    const bool hit = setup.queries[k].observation == broken || setup.queries[k].targets == std::vector<std::uint32_t>{broken};
    CHECK(nan_ranks[k] == (hit ? setup.database.size() : 1));
    worst += hit;
  }
  CHECK(worst >= 3);
}

TEST_CASE("GEMM squared distances equal a loop, box statistics and completeness bins", "[evaluation]") {
  DescriptorMatrix a = DescriptorMatrix::Random(5, 7), b = DescriptorMatrix::Random(5, 4);
  const auto d = squared_distances(a, b);
  REQUIRE(d.rows() == 7);
  REQUIRE(d.cols() == 4);
  for (int i = 0; i < 7; ++i)
    for (int j = 0; j < 4; ++j) CHECK(d(i, j) == Approx((a.col(i) - b.col(j)).squaredNorm()).margin(1e-5));
  const auto s = box_stats({5, 1, 3, 2, 4});
  CHECK(s.median == 3);
  CHECK(s.q1 == 2);
  CHECK(s.q3 == 4);
  CHECK(s.mean == 3);
  RetrievalSetup setup;
  setup.queries = {{0, {}, 0.05}, {1, {}, 0.55}, {2, {}, 1.0}, {3, {}, 0.999}};
  const auto bins = ranks_by_completeness(setup, {1, 2, 3, 5}, 10);
  CHECK(bins[0].count == 1);
  CHECK(bins[5].count == 1);
  CHECK(bins[9].count == 2);
  CHECK(bins[9].median == 4);
}

TEST_CASE("observation completeness is the share of the track's last observation's points", "[evaluation]") {
  const auto d = grid_dataset();
  const auto c = observation_completeness(d);
  REQUIRE(c.size() == d.observations.size());
  for (std::size_t i = 0; i < c.size(); ++i) {  // 10, 20, 30 points per visit: 1/3, 2/3, 1
    const int s = int(i % 3);
    CHECK(c[i] == Approx(double(10 + 10 * s) / 30.0));
  }
}
