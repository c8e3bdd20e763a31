// Retrieval between the segments of scan pairs (evaluation/scan_pairs.hpp): the pair list, the
// pairing by centroid and the ranking against brute-force oracles, and the whole chain on
// synthetic scans with known poses and planted objects.

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include <catch2/catch.hpp>

#include "segmap/common/error.hpp"
#include "segmap/description/segment_describer.hpp"
#include "segmap/evaluation/scan_pairs.hpp"
#include "segmap/io/kitti.hpp"
#include "planted_scans.hpp"
#include "test_support.hpp"

using namespace segmap;
using namespace segmap::evaluation;
using Catch::Matchers::Contains;

TEST_CASE("parse_scan_pairs reads frames, ranges and comments", "[evaluation]") {
  const auto p = parse_scan_pairs("# a comment\n00 0 5\n\n  00   0-5 15  # accumulated\n08 720 1500\n", "pairs.txt");
  REQUIRE(p.size() == 3);
  CHECK(p[0].sequence == "00");
  CHECK(p[0].a == ScanSpan{0, 0});
  CHECK(p[0].b == ScanSpan{5, 5});
  CHECK(p[1].a == ScanSpan{0, 5});
  CHECK(p[1].a.text() == "0-5");
  CHECK(p[1].text() == "00 0-5 15");
  CHECK(p[2].b == ScanSpan{1500, 1500});
}

TEST_CASE("parse_scan_pairs names the file, the line and the problem", "[evaluation]") {
  auto error_of = [](const std::string& text) {
    try {
      parse_scan_pairs(text, "my-pairs.txt");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  CHECK_THAT(error_of("00 0 5\n00 3\n"), Contains("my-pairs.txt:2") && Contains("expected 'SEQUENCE A B'"));
  CHECK_THAT(error_of("00 0 5 7\n"), Contains("my-pairs.txt:1") && Contains("4 fields"));
  CHECK_THAT(error_of("00 x 5\n"), Contains("'x' is not a frame number"));
  CHECK_THAT(error_of("00 -3 5\n"), Contains("not a frame number"));
  CHECK_THAT(error_of("00 5-2 7\n"), Contains("runs backwards"));
  CHECK_THAT(error_of("00 4 4\n"), Contains("with itself"));
  CHECK_THAT(error_of("# nothing\n\n"), Contains("no scan pairs"));
}

TEST_CASE("scan_pairs_within takes every pair within the distance and the frame gap", "[evaluation]") {
  const std::vector<std::size_t> frames{0, 1, 2, 10};
  const std::vector<Eigen::Vector3d> pos{{0, 0, 0}, {1, 0, 0}, {5, 0, 0}, {0.5, 0, 0}};
  const auto p = scan_pairs_within("00", frames, pos, 2.0, 1);
  REQUIRE(p.size() == 3);  // 0-1, 0-10, 1-10
  CHECK(p[0].text() == "00 0 1");
  CHECK(p[1].text() == "00 0 10");
  CHECK(p[2].text() == "00 1 10");
  CHECK(scan_pairs_within("00", frames, pos, 2.0, 5).size() == 2);
}

TEST_CASE("pair_segments_by_centroid finds the mutual nearest neighbours within the distance", "[evaluation]") {
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-20, 20);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<Eigen::Vector3d> a(std::size_t(5 + trial)), b(std::size_t(3 + 2 * trial));
    for (auto& p : a) p = {u(rng), u(rng), 0.1 * u(rng)};
    for (auto& p : b) p = {u(rng), u(rng), 0.1 * u(rng)};
    const double max_d = 4.0;
    const auto got = pair_segments_by_centroid(a, b, max_d);
    // Oracle: (i, j) pairs when no other segment of either side is closer to the other one.
    std::vector<std::pair<std::size_t, std::size_t>> want;
    for (std::size_t i = 0; i < a.size(); ++i)
      for (std::size_t j = 0; j < b.size(); ++j) {
        const double d = (a[i] - b[j]).norm();
        bool best = d <= max_d;
        for (std::size_t k = 0; k < b.size() && best; ++k) best = k == j || (a[i] - b[k]).norm() > d;
        for (std::size_t k = 0; k < a.size() && best; ++k) best = k == i || (a[k] - b[j]).norm() > d;
        if (best) want.emplace_back(i, j);
      }
    CHECK(got == want);
  }
  CHECK(pair_segments_by_centroid({}, {{0, 0, 0}}, 1.0).empty());
}

TEST_CASE("rank_in_database counts the segments at least as close as the partner", "[evaluation]") {
  std::mt19937 rng(9);
  std::normal_distribution<float> g;
  for (int trial = 0; trial < 30; ++trial) {
    const int dim = 4, n = 3 + trial;
    DescriptorMatrix db(dim, n);
    for (Eigen::Index i = 0; i < db.size(); ++i) db.data()[i] = g(rng);
    Eigen::VectorXf q(dim);
    for (int i = 0; i < dim; ++i) q(i) = g(rng);
    const std::size_t partner = std::size_t(trial % n);
    // Oracle: sort by distance, the partner after every other segment at its distance.
    std::vector<std::pair<double, int>> order;  // (distance, 0 for others, 1 for the partner)
    for (int j = 0; j < n; ++j) order.push_back({(db.col(j) - q).cast<double>().norm(), std::size_t(j) == partner});
    std::sort(order.begin(), order.end());
    const auto it = std::find_if(order.begin(), order.end(), [](const auto& x) { return x.second == 1; });
    CHECK(rank_in_database(q, db, partner) == std::size_t(it - order.begin()) + 1);
  }
  // Equal descriptors: the partner comes last; a NaN query ranks last.
  const DescriptorMatrix same = DescriptorMatrix::Ones(3, 5);
  CHECK(rank_in_database(Eigen::VectorXf::Ones(3), same, 2) == 5);
  Eigen::VectorXf nan_q = Eigen::VectorXf::Zero(3);
  nan_q(1) = std::numeric_limits<float>::quiet_NaN();
  CHECK(rank_in_database(nan_q, same, 0) == 5);
  // A NaN descriptor of another segment counts against the partner.
  DescriptorMatrix db = DescriptorMatrix::Zero(3, 3);
  db(0, 1) = std::numeric_limits<float>::quiet_NaN();
  db(0, 2) = 5.0f;
  CHECK(rank_in_database(Eigen::VectorXf::Zero(3), db, 0) == 2);
}

TEST_CASE("summarize_ranks gives the median, top-1, top-5 and the chance level", "[evaluation]") {
  std::vector<PairQuery> q(4);
  const std::size_t ranks[] = {1, 1, 3, 9}, candidates[] = {10, 10, 20, 20};
  for (int i = 0; i < 4; ++i) q[std::size_t(i)].rank = ranks[i], q[std::size_t(i)].candidates = candidates[i];
  const auto s = summarize_ranks(q);
  CHECK(s.queries == 4);
  CHECK(s.median_rank == Approx(2.0));
  CHECK(s.top1 == Approx(0.5));
  CHECK(s.top5 == Approx(0.75));
  CHECK(s.chance_top1 == Approx((0.1 + 0.1 + 0.05 + 0.05) / 4));
  CHECK(std::isnan(summarize_ranks({}).median_rank));
}

TEST_CASE("scan pairs on synthetic scans with known poses pair the planted objects and rank as the oracle",
          "[evaluation]") {
  test::TempDir dir("segmap-scan-pairs");
  const auto world = test::write_planted_scans(dir / "kitti");
  const auto& centres = world.centres;
  const auto seq = io::KittiSequence::open(dir / "kitti", "00");
  segmentation::SegmentationPipelineConfig cfg;
  cfg.ground_removal.enabled = false;  // no ground in this world
  const auto a = segment_span(seq, {0, 0}, cfg, true);
  const auto b = segment_span(seq, {1, 1}, cfg, true);
  REQUIRE(a.segments.size() == centres.size());
  REQUIRE(b.segments.size() == centres.size());
  CHECK(a.classes.empty());  // no label files
  CHECK((a.sensor_position - world.poses[0].translation()).norm() < 1e-9);
  const auto corr = pair_segments_by_centroid(a.centroids, b.centroids, 2.0);
  REQUIRE(corr.size() == centres.size());
  for (const auto& [i, j] : corr) {  // the same planted object on both sides, where it was planted
    std::size_t nearest = 0;
    for (std::size_t k = 1; k < centres.size(); ++k)
      if ((a.centroids[i].cast<float>() - centres[k]).norm() < (a.centroids[i].cast<float>() - centres[nearest]).norm())
        nearest = k;
    CHECK((a.centroids[i].cast<float>() - centres[nearest]).norm() < 0.1f);
    CHECK((b.centroids[j].cast<float>() - centres[nearest]).norm() < 0.1f);
  }
  // Ranking with the eigenvalue descriptor, against ranks from the distance matrix.
  const auto eigen = description::make_eigen_describer();
  auto describe = [&](const SpanSegments& s) {
    std::vector<const std::vector<Eigen::Vector3f>*> pts;
    for (const auto& x : s.segments) pts.push_back(&x.points);
    return eigen->describe(pts);
  };
  const auto da = describe(a), db = describe(b);
  const auto q = rank_pair(a, b, corr, da, db);
  REQUIRE(q.size() == 2 * corr.size());
  for (const auto& x : q) {
    const auto& dq = x.a_to_b ? da : db;
    const auto& dd = x.a_to_b ? db : da;
    std::size_t closer = 0;
    const double dp = (dd.col(Eigen::Index(x.partner)) - dq.col(Eigen::Index(x.query))).norm();
    for (Eigen::Index j = 0; j < dd.cols(); ++j)
      closer += std::size_t(j) != x.partner && (dd.col(j) - dq.col(Eigen::Index(x.query))).norm() <= dp;
    CHECK(x.rank == closer + 1);
    CHECK(x.candidates == centres.size());
  }
  // Whole, distinct objects seen twice: every one is its partner's nearest descriptor.
  CHECK(summarize_ranks(q).top1 == Approx(1.0));

  // A span over a frame that does not exist is an error that names the folder and the scan.
  try {
    segment_span(seq, {0, 2}, cfg, false);
    FAIL("no error");
  } catch (const InputError& e) {
    CHECK_THAT(std::string(e.what()), Contains("scan 2 of span 0-2 does not exist") && Contains("000002.bin"));
  }
}
