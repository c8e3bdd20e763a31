// Pose graph on a synthetic drifting drive with a loop; KITTI devkit errors.
#include <random>

#include <catch2/catch.hpp>

#include "segmap/localization/pose_graph.hpp"
#include "segmap/localization/trajectory_errors.hpp"

using namespace segmap;
using namespace segmap::localization;

namespace {
// A 2-lap-ish rectangle-free drive: a circle of radius 60 m, 1 m steps, driven once and a bit.
PoseList circle_drive(std::size_t n, double radius) {
  PoseList gt;
  for (std::size_t i = 0; i < n; ++i) {
    const double a = double(i) / radius;  // 1 m per step
    Pose p = Pose::Identity();
    p.translation() = Eigen::Vector3d(radius * std::sin(a), radius * (1 - std::cos(a)), 0.0);
    p.linear() = Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    gt.push_back(p);
  }
  return gt;
}
// Odometry with a yaw bias, a scale error and noise: it drifts.
PoseList drift(const PoseList& gt, std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  PoseList od{gt[0]};
  for (std::size_t i = 1; i < gt.size(); ++i) {
    Pose d = gt[i - 1].inverse() * gt[i];
    d.translation() *= 1.01;
    d.translation() += 0.01 * Eigen::Vector3d(n(rng), n(rng), 0.2 * n(rng));
    d.linear() = d.linear() * Eigen::AngleAxisd(0.002 + 0.0005 * n(rng), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    od.push_back(od.back() * d);
  }
  return od;
}
}  // namespace

TEST_CASE("pose graph with loop closures reduces the end-point drift", "[localization][pose_graph]") {
  std::mt19937 rng(11);
  const double radius = 60.0;
  const std::size_t n = static_cast<std::size_t>(2 * M_PI * radius) + 60;  // one lap and 60 m more
  const PoseList gt = circle_drive(n, radius);
  const PoseList od = drift(gt, rng);
  const double drift_before = (od.back().translation() - gt.back().translation()).norm();
  REQUIRE(drift_before > 3.0);

  for (const std::string loss : {"cauchy", "huber"}) {
    PoseGraphConfig cfg;
    cfg.robust_loss = loss;
    PoseGraph graph(cfg);
    graph.add_pose(od[0]);
    const std::size_t lap = static_cast<std::size_t>(2 * M_PI * radius);
    for (std::size_t i = 1; i < n; ++i) {
      graph.add_pose_with_odometry(od[i - 1].inverse() * od[i]);
      // Loop closures arrive one by one as the second lap revisits the start (true relative poses),
      // and the graph is re-optimised incrementally; one wrong closure is mixed in.
      if (i >= lap && (i - lap) % 10 == 0) {
        const std::size_t j = i - lap;
        graph.add_loop_closure(j, i, gt[j].inverse() * gt[i]);
        if (i == lap + 30) {
          Pose wrong = gt[j].inverse() * gt[i];
          wrong.translation() += Eigen::Vector3d(15, -10, 0);
          graph.add_loop_closure(j + 5, i, wrong);
        }
        const auto s = graph.optimize();
        REQUIRE(s.usable);
      }
    }
    const double drift_after = (graph.pose(n - 1).translation() - gt.back().translation()).norm();
    INFO(loss << ": drift before " << drift_before << " m, after " << drift_after << " m");
    // The closures tie the end to the first lap's poses, which themselves drifted over their
    // first ~60 m (~1.5 m here): the end cannot be much better than that.
    CHECK(drift_after < 0.1 * drift_before);
    const auto e_od = kitti_errors(gt, od);
    const auto e_pg = kitti_errors(gt, graph.poses());
    CHECK(e_pg.translation_percent < e_od.translation_percent);
  }
}

TEST_CASE("KITTI devkit errors of known trajectories", "[localization][kitti_errors]") {
  const PoseList gt = circle_drive(1000, 100.0);
  const auto zero = kitti_errors(gt, gt);
  CHECK(zero.segments > 0);
  CHECK(zero.translation_percent == Approx(0.0).margin(1e-9));
  CHECK(zero.rotation_deg_per_m == Approx(0.0).margin(1e-6));

  // A straight drive estimated 2 % too long: 2 % translation error, no rotation error.
  PoseList line, longer;
  for (int i = 0; i < 1000; ++i) {
    Pose p = Pose::Identity();
    p.translation() = Eigen::Vector3d(i, 0, 0);
    line.push_back(p);
    p.translation() *= 1.02;
    longer.push_back(p);
  }
  const auto e = kitti_errors(line, longer);
  CHECK(e.translation_percent == Approx(2.0).epsilon(1e-6));
  CHECK(e.rotation_deg_per_m == Approx(0.0).margin(1e-6));
  // Starts every 10 frames, 8 lengths, only segments that fit: 100 m from 90 starts, ... 800 m from 20.
  std::size_t expect = 0;
  for (int len = 100; len <= 800; len += 100) expect += static_cast<std::size_t>((999 - len) / 10 + 1);
  CHECK(e.segments == expect);

  // A constant yaw rate error of 0.01 deg per metre shows up as ~0.01 deg/m.
  PoseList turned;
  for (int i = 0; i < 1000; ++i) {
    Pose p = Pose::Identity();
    p.linear() = Eigen::AngleAxisd(0.01 * M_PI / 180 * i, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    p.translation() = line[static_cast<std::size_t>(i)].translation();
    turned.push_back(p);
  }
  CHECK(kitti_errors(line, turned).rotation_deg_per_m == Approx(0.01).epsilon(1e-3));
  CHECK_THROWS(kitti_errors(line, PoseList(3)));
}
