// Ground-truth correspondences and classes on a hand-built dataset.

#include <random>

#include <catch2/catch.hpp>

#include "ground_truth.hpp"

using namespace segmap;
using namespace segmap::dataset;
using namespace segmap::tools;

namespace {
// An observation of a box of `size` at `centre` (world), with `n` random points on its volume.
SegmentObservation box_obs(std::uint32_t seq, std::uint32_t track, std::uint32_t scan, double time,
                           const Eigen::Vector3d& centre, const Eigen::Vector3d& size, int n, std::uint16_t instance,
                           std::mt19937& rng) {
  SegmentObservation o;
  o.sequence = seq, o.track = track, o.scan = scan, o.time = time, o.instance = instance;
  o.centroid = centre;
  o.T_world_local = Eigen::Translation3d(centre) * Pose::Identity();
  std::uniform_real_distribution<float> u(-0.5f, 0.5f);
  for (int i = 0; i < n; ++i) o.points.emplace_back(u(rng) * float(size.x()), u(rng) * float(size.y()), u(rng) * float(size.z()));
  // Make the hull the full box: add its corners.
  for (int c = 0; c < 8; ++c)
    o.points.emplace_back((c & 1 ? 0.5f : -0.5f) * float(size.x()), (c & 2 ? 0.5f : -0.5f) * float(size.y()),
                          (c & 4 ? 0.5f : -0.5f) * float(size.z()));
  return o;
}

// Two visits of three objects (tracks 0-2 at t~10 s, tracks 10-12 at t~100 s), plus a
// track 3 merged into track 0, and a far-away lone track 20.
SegmentDataset two_visits() {
  std::mt19937 rng(1);
  SegmentDataset d;
  d.sequences = {{"00", "sim"}};
  const Eigen::Vector3d size(2, 2, 2);
  const std::vector<Eigen::Vector3d> objects{{0, 0, 1}, {10, 0, 1}, {20, 5, 1}};
  for (std::uint32_t k = 0; k < 3; ++k) {
    // First visit: growing observations 40 -> 200 points; second visit shifted by 0.5 m (J = 0.6).
    for (int step = 0; step < 4; ++step)
      d.observations.push_back(box_obs(0, k, 100 + step, 10.0 + step, objects[k], size, 40 + 50 * step, k + 1, rng));
    for (int step = 0; step < 3; ++step)
      d.observations.push_back(box_obs(0, 10 + k, 900 + step, 100.0 + step,
                                       objects[k] + Eigen::Vector3d(0.5, 0, 0), size, 60 + 60 * step, k + 1, rng));
  }
  // Track 3 (merged into 0 at scan 104): tiny first observation (under 5 % of its final size).
  d.observations.push_back(box_obs(0, 3, 101, 11.0, {0, 2.5, 1}, {1, 1, 1}, 2, 9, rng));
  d.observations.push_back(box_obs(0, 3, 103, 13.0, {0, 2.5, 1}, {1, 1, 1}, 300, 9, rng));
  d.merges.push_back({0, 104, 3, 0});
  // A lone track far from everything, seen once: a class of one observation, dropped.
  d.observations.push_back(box_obs(0, 20, 500, 50.0, {100, 100, 1}, size, 100, 20, rng));
  return d;
}
}  // namespace

TEST_CASE("candidate pairs are complete observations of different visits within the distance", "[dataset_tools]") {
  auto d = two_visits();
  CorrespondenceConfig cc;
  const auto pairs = candidate_pairs(d, cc);
  // Objects 0..2: (track k, track 10+k). Track 3's centroid is 2.5 m from track 0 but of the
  // same visit (2 s apart) -> not a candidate; it is 2.55 m from track 10 (second visit) -> candidate.
  REQUIRE(pairs.size() == 4);
  int object_pairs = 0;
  for (const auto& p : pairs) {
    const auto &a = d.observations[p.a], &b = d.observations[p.b];
    CHECK(std::abs(a.time - b.time) > cc.min_time_gap_s);
    CHECK(p.centroid_distance <= cc.max_centroid_distance_m);
    if (a.instance == b.instance) {
      ++object_pairs;
      // Two 2 m boxes offset by 0.5 m: I = 1.5 * 2 * 2 = 6, U = 16 - 6 = 10.
      CHECK(p.jaccard == Approx(0.6).margin(0.02));
    } else {
      CHECK(p.jaccard == Approx(0.0).margin(1e-9));
    }
    // Only last observations are candidates.
    for (const auto& o : d.observations)
      if (o.track == a.track) CHECK(o.scan <= a.scan);
  }
  CHECK(object_pairs == 3);
  cc.min_time_gap_s = 1000;
  CHECK(candidate_pairs(d, cc).empty());
}

TEST_CASE("classes join tracks by merges and correspondences, with the paper's filters", "[dataset_tools]") {
  auto d = two_visits();
  CorrespondenceConfig cc;
  ClassConfig cls;
  const auto pairs = candidate_pairs(d, cc);
  select_correspondences(d, pairs, cc, cls);
  REQUIRE(d.correspondences.size() == 3);
  assign_classes(d, cls);
  // Objects 0, 1, 2 (track 3 joined to object 0 by the merge); track 20 has one observation: dropped.
  CHECK(d.num_classes == 3);
  auto class_of_track = [&](std::uint32_t t) {
    std::int32_t c = -2;
    for (const auto& o : d.observations)
      if (o.track == t && o.class_id >= 0) c = o.class_id;
    return c;
  };
  CHECK(class_of_track(0) == class_of_track(10));
  CHECK(class_of_track(0) == class_of_track(3));
  CHECK(class_of_track(1) == class_of_track(11));
  CHECK(class_of_track(1) != class_of_track(0));
  CHECK(class_of_track(20) == -2);
  for (const auto& o : d.observations) {
    if (o.track == 3 && o.points.size() < 20) CHECK(o.class_id == -1);  // 10 of 308 points: under 5 %
    if (o.class_id < 0) CHECK(o.split == Split::kTrain);
  }
  // Deterministic: the same input gives the same classes and splits; another seed another split.
  auto d2 = two_visits();
  select_correspondences(d2, pairs, cc, cls);
  assign_classes(d2, cls);
  bool same = true;
  for (std::size_t i = 0; i < d.observations.size(); ++i)
    same &= d.observations[i].class_id == d2.observations[i].class_id && d.observations[i].split == d2.observations[i].split;
  CHECK(same);
  std::size_t val = 0, trained = 0;
  for (const auto& o : d.observations) val += o.split == Split::kValidation, trained += o.class_id >= 0;
  CHECK(val > 0);
  CHECK(val < trained);
}

TEST_CASE("ground-truth quality counts precision and recall against instances", "[dataset_tools]") {
  auto d = two_visits();
  const auto pairs = candidate_pairs(d, {});
  const auto q = ground_truth_quality(d, pairs, {0.1, 0.3, 0.7});
  REQUIRE(q.size() == 3);
  CHECK(q[0].same_instance_candidates == 3);
  CHECK(q[0].accepted == 3);
  CHECK(q[0].precision() == 1.0);
  CHECK(q[1].recall() == 1.0);
  CHECK(q[2].accepted == 0);  // J = 0.6 < 0.7
  CHECK(q[2].recall() == 0.0);
  const auto stats = sequence_stats(d);
  REQUIRE(stats.size() == 1);
  CHECK(stats[0].tracks == 8);
  CHECK(stats[0].observations == d.observations.size());
}

#include "dataset_merge.hpp"

TEST_CASE("merging datasets shifts sequence, observation and class indices", "[dataset_tools]") {
  auto a = two_visits();
  auto b = two_visits();
  select_correspondences(a, candidate_pairs(a, {}), {}, {});
  assign_classes(a, {});
  select_correspondences(b, candidate_pairs(b, {}), {}, {});
  assign_classes(b, {});
  b.sequences[0].name = "05";
  const auto m = merge_datasets({a, b});
  REQUIRE(m.sequences.size() == 2);
  CHECK(m.num_classes == a.num_classes + b.num_classes);
  REQUIRE(m.observations.size() == a.observations.size() + b.observations.size());
  const std::size_t n = a.observations.size();
  CHECK(m.observations[n].sequence == 1);
  CHECK(m.observations[n].class_id == (b.observations[0].class_id < 0 ? -1 : b.observations[0].class_id + a.num_classes));
  REQUIRE(m.correspondences.size() == a.correspondences.size() + b.correspondences.size());
  CHECK(m.correspondences.back().a == b.correspondences.back().a + n);
  CHECK(m.merges.back().sequence == 1);
}
