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

  for (const std::string loss : {"huber", "none"}) {
    PoseGraphConfig cfg;
    cfg.robust_loss = loss;
    // This odometry is poor (a heading bias of 0.11 deg/m, 20x KITTI's), and the graph is told so:
    // with the defaults (0.01 deg/m) the drift looks impossible and the robust loss drops the closures.
    cfg.odometry_sigma_rad_per_m = 0.002;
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
        if (i >= lap + 30) CHECK(graph.num_rejected_closures() == 1);  // the wrong one, and only it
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

TEST_CASE("closures with a few degrees of heading error do not bend the rest of the drive",
          "[localization][pose_graph]") {
  // One lap of a 60 m circle, back at the start, then 500 m straight on where nothing is revisited.
  // The closures at the start of the second lap are what a centroid alignment gives: positions
  // within 0.3-0.5 m, the heading 2 deg off (all the same way, as from segments seen from the other
  // side). The odometry drifts like a real one (1 % scale, 0.005 deg/m heading bias). A pose graph
  // that trusts the closures' heading more than the odometry's rotates the 500 m by 2 deg (17 m at
  // the end); the defaults must leave the drive at least as good as the odometry.
  std::mt19937 rng(5);
  std::normal_distribution<double> nd(0.0, 1.0);
  const double radius = 60.0;
  const std::size_t lap = static_cast<std::size_t>(2 * M_PI * radius), n = lap + 560;
  PoseList gt{Pose::Identity()}, od{Pose::Identity()};
  for (std::size_t i = 1; i < n; ++i) {
    Pose d = Pose::Identity();
    d.translation() = Eigen::Vector3d(1.0, 0, 0);
    if (i <= lap) d.linear() = Eigen::AngleAxisd(1.0 / radius, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    gt.push_back(gt.back() * d);
    Pose e = d;
    e.translation() = 1.01 * d.translation() + 0.005 * Eigen::Vector3d(nd(rng), nd(rng), 0.2 * nd(rng));
    e.linear() = d.linear() * Eigen::AngleAxisd(8.7e-5 + 2e-5 * nd(rng), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    od.push_back(od.back() * e);
  }
  PoseGraphConfig cfg;  // defaults
  PoseGraph graph(cfg);
  graph.add_pose(od[0]);
  for (std::size_t i = 1; i < n; ++i) {
    graph.add_pose_with_odometry(od[i - 1].inverse() * od[i]);
    if (i >= lap && i <= lap + 50 && (i - lap) % 5 == 0) {
      const std::size_t j = i - lap + 3;
      Pose m = gt[j].inverse() * gt[i];
      m.linear() = m.linear() * Eigen::AngleAxisd(2.0 * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      m.translation() += Eigen::Vector3d(0.3 + 0.1 * nd(rng), 0.3 + 0.1 * nd(rng), 0.0);
      graph.add_loop_closure(j, i, m);
      REQUIRE(graph.optimize().usable);
    }
  }
  const auto e_od = position_errors(gt, od), e_pg = position_errors(gt, graph.poses());
  double mean_od = 0, mean_pg = 0, tail_od = 0, tail_pg = 0;
  for (std::size_t i = 0; i < n; ++i) mean_od += e_od[i] / n, mean_pg += e_pg[i] / n;
  for (std::size_t i = lap + 60; i < n; ++i) tail_od += e_od[i], tail_pg += e_pg[i];
  INFO("mean position error: odometry " << mean_od << " m, loop-closed " << mean_pg << " m; after the closures "
                                        << tail_od / double(n - lap - 60) << " -> " << tail_pg / double(n - lap - 60));
  CHECK(mean_pg < mean_od);
  CHECK(tail_pg < tail_od);
  // At the closures themselves the drive is pulled back to within a metre of the truth.
  CHECK(e_pg[lap + 25] < 1.0);
  CHECK(e_od[lap + 25] > 2.0);
}

namespace {
// The oracle: the same least-squares problem solved by dense Gauss-Newton with numerical derivatives.
// Each edge i -> j with measurement (t_ij, q_ij) has the residual
//   [ (R_i^T (t_j - t_i) - t_ij) / sigma_t ;  2 vec(q_ij^-1 q_i^-1 q_j) / sigma_r ]
// (the header's definition), sigmas as PoseGraphConfig sets them; pose 0 is held. A pose is perturbed
// by (dt, dw): t + dt, q * exp(dw / 2).
struct OracleEdge {
  std::size_t i, j;
  Pose meas;
  double st, sr;
};

Eigen::Matrix<double, 6, 1> edge_residual(const OracleEdge& e, const PoseList& x) {
  const Eigen::Quaterniond qi(x[e.i].rotation()), qj(x[e.j].rotation()), qm(e.meas.rotation());
  Eigen::Matrix<double, 6, 1> r;
  r.head<3>() = (x[e.i].rotation().transpose() * (x[e.j].translation() - x[e.i].translation()) - e.meas.translation()) / e.st;
  r.tail<3>() = 2.0 * (qm.conjugate() * qi.conjugate() * qj).vec() / e.sr;
  return r;
}

Pose perturbed(const Pose& p, const Eigen::Matrix<double, 6, 1>& d) {
  Pose out = p;
  out.translation() += d.head<3>();
  const double angle = d.tail<3>().norm();
  if (angle > 0) out.linear() = p.rotation() * Eigen::AngleAxisd(angle, d.tail<3>() / angle).toRotationMatrix();
  return out;
}

double total_cost(const std::vector<OracleEdge>& edges, const PoseList& x) {
  double c = 0;
  for (const auto& e : edges) c += 0.5 * edge_residual(e, x).squaredNorm();
  return c;
}

PoseList gauss_newton(const std::vector<OracleEdge>& edges, PoseList x) {
  const std::size_t n = x.size(), dim = 6 * (n - 1), m = 6 * edges.size();
  for (int iteration = 0; iteration < 100; ++iteration) {
    Eigen::VectorXd r(m);
    for (std::size_t k = 0; k < edges.size(); ++k) r.segment<6>(6 * k) = edge_residual(edges[k], x);
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(m, dim);
    const double h = 1e-7;
    for (std::size_t p = 1; p < n; ++p)
      for (int a = 0; a < 6; ++a) {
        Eigen::Matrix<double, 6, 1> d = Eigen::Matrix<double, 6, 1>::Zero();
        d[a] = h;
        PoseList plus = x, minus = x;
        plus[p] = perturbed(x[p], d);
        minus[p] = perturbed(x[p], -d);
        for (std::size_t k = 0; k < edges.size(); ++k)
          J.block<6, 1>(6 * k, 6 * (p - 1) + a) = (edge_residual(edges[k], plus) - edge_residual(edges[k], minus)) / (2 * h);
      }
    const Eigen::VectorXd step = (J.transpose() * J).ldlt().solve(-J.transpose() * r);
    for (std::size_t p = 1; p < n; ++p) x[p] = perturbed(x[p], step.segment<6>(6 * (p - 1)));
    if (step.norm() < 1e-12) break;
  }
  return x;
}
}  // namespace

TEST_CASE("the pose graph's optimum is a dense Gauss-Newton solve's", "[localization][pose_graph][oracle]") {
  std::mt19937 rng(11);
  std::normal_distribution<double> n(0.0, 1.0);
  PoseGraphConfig cfg;
  cfg.robust_loss = "none";   // the oracle solves plain least squares
  cfg.reject_outliers = false;
  cfg.max_iterations = 200;
  const PoseList truth = circle_drive(8, 6.0);  // 8 poses, 1 m apart on a tight circle: the loop closes
  auto noisy = [&](const Pose& T, double sigma_t, double sigma_r) {
    Pose out = T;
    out.translation() += sigma_t * Eigen::Vector3d(n(rng), n(rng), n(rng));
    const Eigen::Vector3d w = sigma_r * Eigen::Vector3d(n(rng), n(rng), n(rng));
    out.linear() = T.rotation() * Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
    return out;
  };
  PoseGraph graph(cfg);
  std::vector<OracleEdge> edges;
  graph.add_pose(truth[0]);
  for (std::size_t i = 1; i < truth.size(); ++i) {
    const Pose meas = noisy(truth[i - 1].inverse() * truth[i], 0.05, 0.01);
    graph.add_pose_with_odometry(meas);
    const double step = meas.translation().norm();
    edges.push_back({i - 1, i, meas, cfg.odometry_sigma_m + cfg.odometry_sigma_m_per_m * step,
                     cfg.odometry_sigma_rad + cfg.odometry_sigma_rad_per_m * step});
  }
  for (const auto& [i, j] : {std::pair<std::size_t, std::size_t>{7, 0}, {6, 1}}) {
    const Pose meas = noisy(truth[i].inverse() * truth[j], 0.1, 0.02);
    graph.add_loop_closure(i, j, meas);
    edges.push_back({i, j, meas, cfg.loop_sigma_m, cfg.loop_sigma_rad});
  }
  const PoseList start = graph.poses();
  const double cost_before = total_cost(edges, start);
  const PoseGraphSummary s = graph.optimize();
  REQUIRE(s.usable);
  const PoseList oracle = gauss_newton(edges, start);
  const PoseList ours = graph.poses();
  CHECK(total_cost(edges, oracle) < 0.5 * cost_before);  // the closures moved the poses
  CHECK(total_cost(edges, ours) == Approx(total_cost(edges, oracle)).epsilon(1e-6));
  CHECK(s.final_cost == Approx(total_cost(edges, oracle)).epsilon(1e-6));
  for (std::size_t i = 0; i < ours.size(); ++i) {
    INFO("pose " << i);
    CHECK((ours[i].translation() - oracle[i].translation()).norm() < 1e-6);
    CHECK(Eigen::AngleAxisd(ours[i].rotation().transpose() * oracle[i].rotation()).angle() < 1e-6);
  }
}
