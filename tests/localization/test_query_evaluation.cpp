// Map-query evaluation: revisit classification (distance and direction), recall and precision, the precision-recall
// curve over the verification threshold, and Scan Context's ICP refinement. Each fast path is
// checked against a slow oracle written from the definitions in query_evaluation.hpp.
#include <cmath>
#include <limits>
#include <map>
#include <random>

#include <catch2/catch.hpp>

#include "segmap/common/error.hpp"
#include "segmap/localization/map_tools.hpp"
#include "segmap/io/kitti.hpp"
#include "segmap/localization/query_evaluation.hpp"
#include "segmap/localization/scan_context.hpp"

using namespace segmap;
using namespace segmap::localization;

namespace {

// Oracle: the nearest map position by looking at all of them.
double brute_nearest(const std::vector<Eigen::Vector3d>& map, const Eigen::Vector3d& q) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& m : map) best = std::min(best, (m - q).norm());
  return best;
}

// Oracle: the definitions, one query at a time, no shared code with summarize_queries.
struct OracleCounts {
  double recall_revisit, recall_revisit_paper, recall_all, precision_1m, precision_3m;
  std::size_t localized;
  std::size_t same, opposite, same_ok, opposite_ok;
  double recall_same, recall_opposite;
};
OracleCounts oracle(const std::vector<QueryOutcome>& qs, double threshold, bool higher_accepts) {
  std::size_t revisit = 0, revisit_paper = 0, localized = 0, within1 = 0, within3 = 0, revisit_ok = 0,
              revisit_paper_ok = 0, n_same = 0, n_opposite = 0, same_ok = 0, opposite_ok = 0;
  for (const QueryOutcome& q : qs) {
    const bool is_revisit = q.nearest_map_m <= 5.0;
    const bool is_revisit_paper = q.nearest_map_m <= 3.0;
    if (is_revisit) ++revisit;
    if (is_revisit_paper) ++revisit_paper;
    if (is_revisit && q.opposite_direction) ++n_opposite;
    if (is_revisit && !q.opposite_direction) ++n_same;
    bool accepted = false;
    if (q.has_estimate) {
      if (higher_accepts && q.score >= threshold) accepted = true;
      if (!higher_accepts && q.score <= threshold) accepted = true;
    }
    if (!accepted || !std::isfinite(q.error_m)) continue;
    ++localized;
    if (q.error_m <= 1.0) ++within1;
    if (q.error_m <= 3.0) {
      ++within3;
      if (is_revisit) ++revisit_ok;
      if (is_revisit_paper) ++revisit_paper_ok;
      if (is_revisit && q.opposite_direction) ++opposite_ok;
      if (is_revisit && !q.opposite_direction) ++same_ok;
    }
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto frac = [&](std::size_t a, std::size_t b) { return b == 0 ? nan : double(a) / double(b); };
  return {frac(revisit_ok, revisit), frac(revisit_paper_ok, revisit_paper), frac(within3, qs.size()),
          frac(within1, localized), frac(within3, localized), localized,
          n_same, n_opposite, same_ok, opposite_ok, frac(same_ok, n_same), frac(opposite_ok, n_opposite)};
}

bool same(double a, double b) { return (std::isnan(a) && std::isnan(b)) || std::abs(a - b) < 1e-12; }

// A hand-built drive: the map drives a 100 m x 60 m rectangle counter-clockwise, one scan a metre.
std::vector<Eigen::Vector3d> rectangle(double step) {
  std::vector<Eigen::Vector3d> out;
  for (double s = 0; s < 320; s += step) {
    if (s < 100) out.emplace_back(s, 0, 0);
    else if (s < 160) out.emplace_back(100, s - 100, 0);
    else if (s < 260) out.emplace_back(260 - s, 60, 0);
    else out.emplace_back(0, 320 - s, 0);
  }
  return out;
}

}  // namespace

TEST_CASE("localization evaluation: revisit classification: a hand-built drive with known revisits", "[localization][evaluation]") {
  const std::vector<Eigen::Vector3d> map = rectangle(1.0);
  // Queries: on the bottom street (revisits), on a parallel street 4 m and 6 m to the side, a
  // spur far away, and the rectangle's centre (30 m from every street).
  std::vector<Eigen::Vector3d> q;
  std::vector<int> expect_revisit, expect_revisit_paper;
  for (double x = 10.5; x < 20; x += 1) q.emplace_back(x, 0.0, 0), expect_revisit.push_back(1), expect_revisit_paper.push_back(1);
  for (double x = 30; x < 40; x += 1) q.emplace_back(x, -4.0, 0), expect_revisit.push_back(1), expect_revisit_paper.push_back(0);
  for (double x = 30; x < 40; x += 1) q.emplace_back(x, -6.0, 0), expect_revisit.push_back(0), expect_revisit_paper.push_back(0);
  for (double x = 300; x < 310; x += 1) q.emplace_back(x, 0.0, 0), expect_revisit.push_back(0), expect_revisit_paper.push_back(0);
  q.emplace_back(50, 30, 0), expect_revisit.push_back(0), expect_revisit_paper.push_back(0);
  // Height counts: 3-D distance (a bridge 8 m above the street is not the street).
  q.emplace_back(50, 0, 8), expect_revisit.push_back(0), expect_revisit_paper.push_back(0);

  const std::vector<double> d = nearest_distances(map, q);
  REQUIRE(d.size() == q.size());
  for (std::size_t i = 0; i < q.size(); ++i) {
    INFO("query " << i << " at " << q[i].transpose());
    CHECK(std::abs(d[i] - brute_nearest(map, q[i])) < 1e-9);
    CHECK((d[i] <= 5.0) == bool(expect_revisit[i]));
    CHECK((d[i] <= 3.0) == bool(expect_revisit_paper[i]));
  }
  CHECK(std::abs(d[q.size() - 2] - 30.0) < 1e-9);

  // No map: nothing is a revisit.
  for (double x : nearest_distances({}, q)) CHECK(std::isinf(x));
}

TEST_CASE("localization evaluation: nearest map distance equals brute force on random positions", "[localization][evaluation]") {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-200, 200), z(-2, 2);
  std::vector<Eigen::Vector3d> map(1500), q(600);
  for (auto& p : map) p = {u(rng), u(rng), z(rng)};
  for (auto& p : q) p = {u(rng), u(rng), z(rng)};
  const auto d = nearest_distances(map, q);
  const auto n = nearest_map_scans(map, q);
  REQUIRE(n.size() == q.size());
  for (std::size_t i = 0; i < q.size(); ++i) {
    REQUIRE(std::abs(d[i] - brute_nearest(map, q[i])) < 1e-4);  // the centroid index holds float positions
    std::size_t best = 0;  // oracle: the index of the closest map position
    for (std::size_t j = 1; j < map.size(); ++j)
      if ((map[j] - q[i]).norm() < (map[best] - q[i]).norm()) best = j;
    REQUIRE(n[i].index == best);
    REQUIRE(n[i].distance_m == d[i]);
  }
}

namespace {
// KITTI's cam0 convention: x right, y down, z forward. A pose at (x, z) on the ground, turned
// `yaw_right_deg` to the right (about the camera's y axis, which points down) from the first
// frame's forward direction, as a velodyne pose through KITTI 00's Tr (velodyne -> cam0).
Pose velo_from_cam0_ground(double x_right, double z_forward, double yaw_right_deg) {
  Eigen::Matrix3d tr;
  tr << 4.276802385584e-04, -9.999672484946e-01, -8.084491683471e-03, -7.210626507497e-03, 8.081198471645e-03,
      -9.999413164504e-01, 9.999738645903e-01, 4.859485810390e-04, -7.206933692422e-03;
  Pose Tr = Pose::Identity();
  Tr.linear() = Eigen::Quaterniond(tr).normalized().toRotationMatrix();
  Tr.translation() = Eigen::Vector3d(-1.198459927713e-02, -5.403984729748e-02, -2.921968648686e-01);
  Pose P = Pose::Identity();
  P.linear() = Eigen::AngleAxisd(yaw_right_deg * M_PI / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix();
  P.translation() = Eigen::Vector3d(x_right, 0, z_forward);
  return io::velo_pose_from_cam0(P, Tr);
}
}  // namespace

TEST_CASE("localization evaluation: revisit direction: a return pass is opposite, crossings split at 90 degrees",
          "[localization][evaluation]") {
  // The camera's z axis is forward: turned right by a, the velodyne's heading (x axis on the
  // world's x-y plane, y left) is -a; the first frame is the identity.
  CHECK(std::abs(ground_heading_rad(velo_from_cam0_ground(0, 0, 0))) < 1e-12);
  for (double a : {30.0, 90.0, -120.0, 179.0}) {
    INFO("turned right by " << a);
    CHECK(heading_difference_deg(ground_heading_rad(velo_from_cam0_ground(5, 7, a)), -a * M_PI / 180.0) < 0.01);
    // Driving forward 10 m moves the velodyne along its own heading (to 0.03 degrees: in KITTI's Tr the
    // velodyne's x axis is that far from the camera's z axis).
    const Pose p0 = velo_from_cam0_ground(5, 7, a);
    const Pose p1 = velo_from_cam0_ground(5 + 10 * std::sin(a * M_PI / 180.0), 7 + 10 * std::cos(a * M_PI / 180.0), a);
    const Eigen::Vector3d step = p1.translation() - p0.translation();
    CHECK(heading_difference_deg(std::atan2(step.y(), step.x()), ground_heading_rad(p0)) < 0.05);
  }

  // The map: a straight pass of 100 m along the first frame's forward direction, one scan a metre.
  PoseList map;
  for (int i = 0; i < 100; ++i) map.push_back(velo_from_cam0_ground(0, i, 0));
  // Queries, with how far along the pass they are, the expected heading difference and direction.
  struct Expect { double along_m, difference_deg; bool opposite; };
  PoseList q;
  std::vector<Expect> want;
  auto add = [&](double x, double z, double yaw, double difference, bool opposite) {
    q.push_back(velo_from_cam0_ground(x, z, yaw));
    want.push_back({z, difference, opposite});
  };
  // The same pass again, 1 m to the right, weaving by up to 40 degrees: same direction.
  for (int i = 0; i < 9; ++i) add(1, 30.3 + i, 10.0 * (i - 4), 10.0 * std::abs(i - 4), false);
  // The return pass the other way in the lane 3.5 m to the left, weaving by up to 40 degrees: opposite.
  for (int i = 0; i < 9; ++i) add(-3.5, 80.0 - 7 * i, 180.0 + 10.0 * (i - 4), 180.0 - 10.0 * std::abs(i - 4), true);
  // A street crossing the pass at 50 m: 88 degrees to either side is the same direction, 92 the opposite.
  for (double yaw : {88.0, -88.0, 92.0, -92.0})
    for (double x = -4; x <= 4; x += 2) add(x, 50.0, yaw, std::abs(yaw), std::abs(yaw) > 90);

  const std::vector<QueryRevisit> r = classify_revisits(map, q, QueryEvaluationConfig{});
  REQUIRE(r.size() == q.size());
  std::size_t opposite = 0;
  for (std::size_t i = 0; i < q.size(); ++i) {
    INFO("query " << i << " at " << q[i].translation().transpose() << ", heading difference "
                  << r[i].heading_difference_deg);
    // Its nearest map scan (oracle: all of them) is level with it on the pass, within 5 m.
    std::size_t best = 0;
    for (std::size_t j = 1; j < map.size(); ++j)
      if ((map[j].translation() - q[i].translation()).norm() < (map[best].translation() - q[i].translation()).norm())
        best = j;
    CHECK(r[i].nearest.index == best);
    CHECK(std::abs(double(best) - want[i].along_m) <= 1.0);
    CHECK(r[i].nearest.distance_m == Approx((map[best].translation() - q[i].translation()).norm()));
    CHECK(r[i].nearest.distance_m <= 5.0);
    CHECK(r[i].heading_difference_deg == Approx(want[i].difference_deg).margin(0.05));
    CHECK(r[i].opposite_direction == want[i].opposite);
    opposite += r[i].opposite_direction;
  }
  CHECK(opposite == 9 + 10);

  // Exactly 90 degrees is the same direction ("more than 90" is opposite); the threshold is a setting.
  CHECK(heading_difference_deg(0, M_PI / 2) == 90.0);
  CHECK(heading_difference_deg(-3.0, 3.0) == Approx((2 * M_PI - 6.0) * 180 / M_PI));  // wraps around
  CHECK(heading_difference_deg(0.5, 0.5 + 4 * M_PI) == Approx(0.0).margin(1e-9));
  PoseList along_x(1, Pose::Identity()), along_minus_y(1, Pose::Identity());
  along_minus_y[0].linear() << 0, 1, 0, -1, 0, 0, 0, 0, 1;  // exactly, not through cos(pi / 2)
  const QueryRevisit right_angle = classify_revisits(along_x, along_minus_y, QueryEvaluationConfig{})[0];
  CHECK(right_angle.heading_difference_deg == 90.0);
  CHECK_FALSE(right_angle.opposite_direction);
  QueryEvaluationConfig strict;
  strict.opposite_heading_deg = 45;
  CHECK(classify_revisits(along_x, along_minus_y, strict)[0].opposite_direction);

  // No map: no nearest scan, nothing opposite.
  for (const QueryRevisit& x : classify_revisits({}, q, QueryEvaluationConfig{})) {
    CHECK(x.nearest.index == NearestMapScan::kNone);
    CHECK(std::isinf(x.nearest.distance_m));
    CHECK_FALSE(x.opposite_direction);
  }
}

TEST_CASE("localization evaluation: online revisits: the second lap revisits, the first does not", "[localization][evaluation]") {
  // Two laps of the rectangle at 10 m/s (one scan a metre, 0.1 s apart), then a spur.
  std::vector<Eigen::Vector3d> pos;
  for (int lap = 0; lap < 2; ++lap)
    for (const auto& p : rectangle(1.0)) pos.push_back(p + Eigen::Vector3d(0, lap * 2.0, 0));  // lap 2: 2 m to the side
  for (int i = 0; i < 50; ++i) pos.emplace_back(-10.0 - i, -50.0, 0.0);
  std::vector<double> t;
  for (std::size_t i = 0; i < pos.size(); ++i) t.push_back(0.1 * double(i));
  const double gap = 20.0;  // 200 m of driving: the rectangle's corners do not count
  const auto rv = online_revisits(pos, t, 5.0, gap);
  std::size_t n = 0;
  for (std::size_t i = 0; i < pos.size(); ++i) {
    bool oracle_rv = false;  // oracle: any scan at least `gap` older within 5 m
    for (std::size_t j = 0; j < i; ++j)
      if (t[j] <= t[i] - gap && (pos[j] - pos[i]).norm() <= 5.0) oracle_rv = true;
    INFO("scan " << i);
    REQUIRE(bool(rv[i]) == oracle_rv);
    n += rv[i];
  }
  // Known by construction: the first lap (320 scans) revisits only where it closes, its last
  // 5 m (scans 315-319 at (0, 5) .. (0, 1), 31 s after scan 0 at the origin); every scan of the
  // second lap (2 m from the first) revisits; the spur does not.
  for (std::size_t i = 0; i < 315; ++i) CHECK(rv[i] == 0);
  for (std::size_t i = 315; i < 640; ++i) CHECK(rv[i] == 1);
  for (std::size_t i = 640; i < pos.size(); ++i) CHECK(rv[i] == 0);
  CHECK(n == 325);
  CHECK_THROWS(online_revisits(pos, std::vector<double>(3, 0.0), 5.0, gap));
}

TEST_CASE("localization evaluation: recall and precision: a hand-counted case and the oracle on random outcomes",
          "[localization][evaluation]") {
  QueryEvaluationConfig cfg;  // 5 m / 3 m revisits, correct within 3 m, precise within 1 m
  // Ten queries, hand-counted (threshold 7, higher accepts):
  //   revisit (nearest 1 m): localized 0.2 m | localized 2 m | localized 40 m (wrong) | clique 5 (not
  //   accepted) | no estimate;  revisit at 4 m: localized 0.5 m;  not revisits (nearest 20 m):
  //   localized 0.3 m (seen from afar) | localized 60 m | nothing | a NaN error (counted, not localized).
  // Driving the other way (last field): the 2 m and the 4 m revisit, and the 0.3 m query that is no
  // revisit (so it counts in neither direction).
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<QueryOutcome> q = {
      {1, true, 9, 0.2, 1}, {1, true, 7, 2.0, 1, true}, {1, true, 8, 40, 90}, {1, true, 5, 0.1, 1}, {1, false, 0, 0, 0},
      {4, true, 12, 0.5, 2, true}, {20, true, 7, 0.3, 1, true}, {20, true, 10, 60, 3}, {20, false, 0, 0, 0},
      {20, true, 11, nan, nan},
  };
  const QuerySummary s = summarize_queries(q, 7, ScoreOrder::kHigherAccepts, cfg);
  CHECK(s.queries == 10);
  CHECK(s.revisit == 6);
  CHECK(s.revisit_paper == 5);
  CHECK(s.localized == 6);  // 0.2, 2, 40, 0.5, 0.3, 60
  CHECK(s.non_finite == 1);
  CHECK(s.correct == 4);    // 0.2, 2, 0.5, 0.3
  CHECK(s.localized_non_revisit == 2);
  CHECK(s.recall_revisit == Approx(3.0 / 6));  // 0.2, 2, 0.5 of 6 revisits
  CHECK(s.recall_revisit_paper == Approx(2.0 / 5));
  CHECK(s.recall_all == Approx(4.0 / 10));
  CHECK(s.precision_precise == Approx(3.0 / 6));  // 0.2, 0.5, 0.3
  CHECK(s.precision_correct == Approx(4.0 / 6));
  CHECK(s.median_error_m == Approx(0.5 * (0.5 + 2.0)));  // of 0.2 0.3 0.5 2 40 60
  // By direction: same 0.2 | 40 (wrong) | clique 5 | no estimate; opposite 2 | 0.5.
  CHECK(s.revisit_same == 4);
  CHECK(s.revisit_opposite == 2);
  CHECK(s.revisit_same_correct == 1);
  CHECK(s.revisit_opposite_correct == 2);
  CHECK(s.recall_revisit_same == Approx(1.0 / 4));
  CHECK(s.recall_revisit_opposite == Approx(1.0));
  const std::string yaml = query_summary_yaml(s, cfg);
  CHECK(yaml.find("precision_1m: 0.5000") != std::string::npos);
  CHECK(yaml.find("precision_3m: 0.6667") != std::string::npos);
  CHECK(yaml.find("recall_revisit: 0.5000") != std::string::npos);
  CHECK(yaml.find("revisit_same: 4, revisit_opposite: 2, revisit_same_correct: 1, revisit_opposite_correct: 2,") !=
        std::string::npos);
  CHECK(yaml.find("recall_revisit_same: 0.2500, recall_revisit_opposite: 1.0000,") != std::string::npos);
  // The keys scripts read are still there, once each.
  for (const char* key : {"{threshold: ", " queries: ", " revisit_queries: ", " localized: ", " correct: ",
                          " recall_revisit: ", " recall_all: ", " median_error_m: "}) {
    INFO(key);
    CHECK(yaml.find(key) != std::string::npos);
    CHECK(yaml.find(key) == yaml.rfind(key));
  }

  // No query drives the other way: opposite recall is undefined (null), same equals all revisits.
  std::vector<QueryOutcome> forward = q;
  for (auto& o : forward) o.opposite_direction = false;
  const QuerySummary fs = summarize_queries(forward, 7, ScoreOrder::kHigherAccepts, cfg);
  CHECK(fs.revisit_same == 6);
  CHECK(fs.revisit_opposite == 0);
  CHECK(fs.recall_revisit_same == Approx(fs.recall_revisit));
  CHECK(std::isnan(fs.recall_revisit_opposite));
  CHECK(query_summary_yaml(fs, cfg).find("recall_revisit_opposite: null") != std::string::npos);

  // Nothing accepted: recall 0, precision undefined (null), never a division by zero.
  const QuerySummary none = summarize_queries(q, 100, ScoreOrder::kHigherAccepts, cfg);
  CHECK(none.localized == 0);
  CHECK(none.recall_revisit == 0.0);
  CHECK(none.recall_revisit_same == 0.0);
  CHECK(none.recall_revisit_opposite == 0.0);
  CHECK(std::isnan(none.precision_correct));
  CHECK(query_summary_yaml(none, cfg).find("precision_3m: null") != std::string::npos);

  // Random outcomes against the oracle, both score orders.
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> near(0, 12), err(0, 8), u(0, 1);
  std::uniform_int_distribution<int> clique(3, 20);
  for (int trial = 0; trial < 50; ++trial) {
    std::vector<QueryOutcome> r(200);
    const bool higher = trial % 2 == 0;
    for (auto& o : r) {
      o.nearest_map_m = near(rng);
      o.has_estimate = u(rng) < 0.9;
      o.score = higher ? clique(rng) : u(rng);
      o.error_m = u(rng) < 0.02 ? nan : err(rng) * err(rng);
      o.rotation_error_deg = err(rng);
      o.opposite_direction = u(rng) < 0.4;
    }
    const double th = higher ? clique(rng) : u(rng);
    const auto got = summarize_queries(r, th, higher ? ScoreOrder::kHigherAccepts : ScoreOrder::kLowerAccepts, cfg);
    const OracleCounts want = oracle(r, th, higher);
    REQUIRE(got.localized == want.localized);
    REQUIRE(same(got.recall_revisit, want.recall_revisit));
    REQUIRE(same(got.recall_revisit_paper, want.recall_revisit_paper));
    REQUIRE(same(got.recall_all, want.recall_all));
    REQUIRE(same(got.precision_precise, want.precision_1m));
    REQUIRE(same(got.precision_correct, want.precision_3m));
    REQUIRE(got.revisit_same == want.same);
    REQUIRE(got.revisit_opposite == want.opposite);
    REQUIRE(got.revisit_same + got.revisit_opposite == got.revisit);
    REQUIRE(got.revisit_same_correct == want.same_ok);
    REQUIRE(got.revisit_opposite_correct == want.opposite_ok);
    REQUIRE(same(got.recall_revisit_same, want.recall_same));
    REQUIRE(same(got.recall_revisit_opposite, want.recall_opposite));
  }
}

TEST_CASE("localization evaluation: precision-recall curve: monotone in the threshold, end points match the summaries",
          "[localization][evaluation]") {
  QueryEvaluationConfig cfg;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> near(0, 10), u(0, 1);
  std::uniform_int_distribution<int> clique(3, 25);
  std::vector<QueryOutcome> seg(400), sc(400);
  for (std::size_t i = 0; i < seg.size(); ++i) {
    const double nm = near(rng);
    const int c = clique(rng);
    // Larger cliques are more often right, as with real verification.
    seg[i] = {nm, u(rng) < 0.95, double(c), u(rng) < 0.3 + 0.03 * c ? 0.2 * u(rng) : 5 + 50 * u(rng), 1.0};
    const double dist = u(rng);
    sc[i] = {nm, true, dist, u(rng) < 1 - dist ? 0.5 * u(rng) : 10 + 50 * u(rng), 2.0};
  }
  const auto ct = clique_thresholds(seg, 3);
  REQUIRE(ct.front() == 3);
  REQUIRE(ct.back() == 26);  // largest clique + 1: nothing accepted
  const auto seg_curve = precision_recall_curve(seg, ct, ScoreOrder::kHigherAccepts, cfg);
  for (std::size_t i = 1; i < seg_curve.size(); ++i) {
    INFO("threshold " << ct[i]);
    CHECK(seg_curve[i].localized <= seg_curve[i - 1].localized);
    CHECK(seg_curve[i].recall_revisit <= seg_curve[i - 1].recall_revisit);
    CHECK(seg_curve[i].recall_all <= seg_curve[i - 1].recall_all);
  }
  // End points: the lowest threshold accepts every estimate, the highest none.
  std::size_t with_estimate = 0;
  for (const auto& o : seg) with_estimate += o.has_estimate;
  CHECK(seg_curve.front().localized == with_estimate);
  CHECK(seg_curve.back().localized == 0);
  CHECK(seg_curve.back().recall_revisit == 0.0);
  // Every point is the single-threshold summary at that threshold (the configured 7 included).
  for (std::size_t i = 0; i < ct.size(); ++i) {
    const auto s = summarize_queries(seg, ct[i], ScoreOrder::kHigherAccepts, cfg);
    CHECK(same(seg_curve[i].recall_revisit, s.recall_revisit));
    CHECK(same(seg_curve[i].precision_correct, s.precision_correct));
  }

  const auto dt = distance_thresholds(0.23);
  REQUIRE(dt.front() == 0.0);
  REQUIRE(dt.back() == 1.0);
  REQUIRE(std::count(dt.begin(), dt.end(), 0.23) == 1);
  const auto sc_curve = precision_recall_curve(sc, dt, ScoreOrder::kLowerAccepts, cfg);
  for (std::size_t i = 1; i < sc_curve.size(); ++i) {
    CHECK(dt[i] > dt[i - 1]);
    CHECK(sc_curve[i].localized >= sc_curve[i - 1].localized);
    CHECK(sc_curve[i].recall_revisit >= sc_curve[i - 1].recall_revisit);
  }
  CHECK(sc_curve.back().localized == sc.size());

  const std::string csv = pr_curve_csv_header(cfg) + pr_curve_csv_rows("segmap", seg_curve);
  CHECK(csv.rfind("method,threshold,queries,revisit_queries,localized,correct,within_1m,precision_1m,precision_3m,", 0) == 0);
  CHECK(std::count(csv.begin(), csv.end(), '\n') == static_cast<long>(ct.size() + 1));
}

TEST_CASE("localization evaluation: voxel_downsample: one mean point per voxel", "[localization][evaluation]") {
  std::mt19937 rng(2);
  std::uniform_real_distribution<float> u(-30, 30);
  PointCloud pts(5000);
  for (auto& p : pts) p = {u(rng), u(rng), u(rng) * 0.1f, 0.f};
  pts.push_back({std::numeric_limits<float>::quiet_NaN(), 0, 0, 0});
  pts.push_back({50, 0, 0, 0});  // beyond max range 40
  const auto got = voxel_downsample(pts, 2.0, 40.0);
  // Oracle: a std::map of voxel keys.
  std::map<std::tuple<long, long, long>, std::pair<Eigen::Vector3d, int>> cells;
  for (const auto& p : pts) {
    if (!std::isfinite(p.x) || std::hypot(p.x, p.y) > 40.0) continue;
    auto& c = cells[{long(std::floor(p.x / 2.0)), long(std::floor(p.y / 2.0)), long(std::floor(p.z / 2.0))}];
    if (c.second == 0) c.first.setZero();
    c.first += Eigen::Vector3d(p.x, p.y, p.z);
    ++c.second;
  }
  REQUIRE(got.size() == cells.size());
  for (const auto& g : got) {
    const auto& c = cells.at({long(std::floor(g.x() / 2.0)), long(std::floor(g.y() / 2.0)), long(std::floor(g.z() / 2.0))});
    CHECK((g.cast<double>() - c.first / c.second).norm() < 1e-4);
  }
}

namespace {
// Boxes of random sizes around a place, seen from `T_place_sensor` (sensor-frame points).
PointCloud boxes(const Pose& T_place_sensor) {
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-35, 35), h(2, 10), w(1, 4);
  PointCloud out;
  const Pose inv = T_place_sensor.inverse();
  auto add = [&](const Eigen::Vector3d& p) {
    const Eigen::Vector3d q = inv * p;
    out.push_back({float(q.x()), float(q.y()), float(q.z()), 0.f});
  };
  for (double x = -40; x <= 40; x += 0.5)
    for (double y = -40; y <= 40; y += 0.5) add({x, y, -1.7});  // ground
  for (int b = 0; b < 30; ++b) {
    const double cx = u(rng), cy = u(rng), top = h(rng), sx = w(rng), sy = w(rng);
    for (double z = -1.7; z < top; z += 0.2)
      for (double t = 0; t < 1; t += 0.02) {
        add({cx + sx * t, cy, z}), add({cx + sx * t, cy + sy, z});
        add({cx, cy + sy * t, z}), add({cx + sx, cy + sy * t, z});
      }
  }
  return out;
}
Pose pose_xyyaw(double x, double y, double yaw) {
  Pose p = Pose::Identity();
  p.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  p.translation() = Eigen::Vector3d(x, y, 0);
  return p;
}
}  // namespace

TEST_CASE("localization evaluation: Scan Context + ICP: a match from the other lane is refined to the true pose",
          "[localization][scancontext][evaluation]") {
  // The map scan at the place's origin; the query 2.5 m to the side and 1 m on, driving the other way.
  const Pose T_w_map = pose_xyyaw(1000, 500, 0.3);
  const Pose rel = pose_xyyaw(1.0, 2.5, M_PI + 0.05);
  const Pose truth = T_w_map * rel;
  const PointCloud map_scan = boxes(Pose::Identity()), query = boxes(rel);
  ScanContextConfig sc;
  ScanContextDatabase db(sc);
  db.add(map_scan, T_w_map);
  const ScanContextMatch m = db.query(make_scan_context(query, sc));
  REQUIRE(m.distance < 1.0);
  const double sc_error = (db.estimated_pose(m).translation() - truth.translation()).norm();
  CHECK(sc_error > 2.5);  // Scan Context can only return the map scan's position
  const ScanContextRefinement r = refine_match_icp(query, map_scan, T_w_map, m.yaw_rad, sc.icp);
  CHECK(r.refined);
  const Pose d = truth.inverse() * r.T_w_query;
  // The fine stage's 0.4 m voxels matter: on 1 m voxels alone (each in its sensor's own grid, so
  // their means differ between the scans) this misses the bound below.
  CHECK(d.translation().norm() < 0.1);
  CHECK(Eigen::AngleAxisd(d.rotation()).angle() < 0.01);

  // Unrelated scans: ICP finds few pairs and the estimate stays Scan Context's.
  PointCloud far = map_scan;
  for (auto& p : far) p.z += 30.f;
  const ScanContextRefinement bad = refine_match_icp(query, far, T_w_map, m.yaw_rad, sc.icp);
  CHECK_FALSE(bad.refined);
  CHECK((bad.T_w_query.translation() - db.estimated_pose(m).translation()).norm() < 1e-9);
}

TEST_CASE("retrieval recall counts a query segment's first true counterpart among its first k, as an oracle does",
          "[localization][retrieval]") {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0.0, 60.0);
  recognition::SegmentMapConfig mc;
  mc.duplicate_distance_m = 0.0;  // keep every segment, also close ones
  recognition::SegmentMap map(4, mc);
  for (int i = 0; i < 300; ++i) {
    recognition::MapSegment s;
    s.id = static_cast<std::uint64_t>(i);
    s.centroid = Eigen::Vector3d(u(rng), u(rng), u(rng) / 20.0);
    map.insert(s, Eigen::VectorXf::Random(4));
  }
  std::vector<Eigen::Vector3d> placed;
  std::vector<std::vector<std::uint32_t>> retrieved;
  std::uniform_int_distribution<std::uint32_t> slot(0, static_cast<std::uint32_t>(map.slots() - 1));
  for (int q = 0; q < 200; ++q) {
    // Half the queries sit next to a map segment, the others anywhere (often with no counterpart).
    placed.push_back(q % 2 ? map.centroid(slot(rng)) + Eigen::Vector3d(0.5, -0.3, 0.1)
                           : Eigen::Vector3d(u(rng) * 2.0, u(rng), 0.0));
    std::vector<std::uint32_t> r;
    for (int k = 0; k < 70; ++k) r.push_back(slot(rng));
    retrieved.push_back(r);
  }
  const double radius = 2.0;
  const RetrievalHits h = retrieval_hits(placed, retrieved, map, radius);
  // Oracle: every map segment's distance, the first retrieved one within the radius.
  RetrievalHits o;
  o.segments = placed.size();
  for (std::size_t q = 0; q < placed.size(); ++q) {
    bool any = false;
    for (std::uint32_t s = 0; s < map.slots(); ++s) any = any || (map.centroid(s) - placed[q]).norm() <= radius;
    if (!any) continue;
    ++o.with_counterpart;
    std::size_t first = retrieved[q].size();
    for (std::size_t j = retrieved[q].size(); j-- > 0;)
      if ((map.centroid(retrieved[q][j]) - placed[q]).norm() <= radius) first = j;
    for (std::size_t i = 0; i < kRetrievalK.size(); ++i) o.hits[i] += first < kRetrievalK[i] ? 1 : 0;
  }
  CHECK(h.segments == o.segments);
  CHECK(h.with_counterpart == o.with_counterpart);
  CHECK(h.with_counterpart > 90);
  CHECK(h.hits == o.hits);
  CHECK(h.hits[0] <= h.hits[1]);

  // The summary: scan recall needs min_consistent hits in one query; k above knn is not reported.
  std::vector<RetrievalHits> queries(3);
  queries[0].with_counterpart = 10, queries[0].hits = {2, 7, 8, 9};
  queries[1].with_counterpart = 10, queries[1].hits = {1, 3, 7, 10};
  queries[2].with_counterpart = 5, queries[2].hits = {5, 5, 5, 5};  // not a revisit
  const std::string y = retrieval_summary_yaml(queries, {1, 1, 0}, 16, 7);
  CHECK_THAT(y, Catch::Contains("revisit_queries: 2"));
  CHECK_THAT(y, Catch::Contains("segment_recall_k8: 0.5000"));  // (7 + 3) / 20
  CHECK_THAT(y, Catch::Contains("scan_recall_k8: 0.5000"));     // query 0 only
  CHECK_THAT(y, Catch::Contains("scan_recall_k16: 1.0000"));
  CHECK_THAT(y, !Catch::Contains("k64"));
  CHECK_THAT(retrieval_summary_yaml({}, {}, 64, 7), Catch::Contains("scan_recall_k8: null"));
  CHECK_THROWS_AS(retrieval_hits(placed, {}, map, radius), InputError);
}

TEST_CASE("a placement is x,y,z,yaw_deg, anything else an error naming it", "[localization][retrieval]") {
  const Pose T = parse_placement("100,-20.5,3,90", "--placement").pose();
  CHECK((T * Eigen::Vector3d(1, 0, 0) - Eigen::Vector3d(100, -19.5, 3)).norm() < 1e-12);
  for (const char* bad : {"", "1,2,3", "1,2,3,4,5", "1,2,,4", "1,2,3,x", "1,2,3,nan", "1,2,3,4,", "1e8,0,0,0"})
    CHECK_THROWS_WITH(parse_placement(bad, "--placement"), Catch::Contains("--placement"));
  const auto [file, placement] = parse_placed_path("/no/such/map.db@10,0,0,45");
  CHECK(file == "/no/such/map.db");
  CHECK(placement.yaw_deg == 45.0);
  CHECK(parse_placed_path("/no/such/map.db").first == "/no/such/map.db");
}
