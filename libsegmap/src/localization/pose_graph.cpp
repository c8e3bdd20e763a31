#include "segmap/localization/pose_graph.hpp"

#include <algorithm>
#include <chrono>
#include <memory>

#include <ceres/ceres.h>

#include "segmap/common/error.hpp"

namespace segmap::localization {

namespace {

struct RelativePoseError {
  RelativePoseError(const Pose& meas, double sigma_t, double sigma_r)
      : t_meas(meas.translation()), q_meas(Eigen::Quaterniond(meas.rotation()).normalized()),
        w_t(1.0 / sigma_t), w_r(1.0 / sigma_r) {}

  template <class T>
  bool operator()(const T* ti, const T* qi, const T* tj, const T* qj, T* residual) const {
    Eigen::Map<const Eigen::Matrix<T, 3, 1>> pa(ti), pb(tj);
    Eigen::Map<const Eigen::Quaternion<T>> qa(qi), qb(qj);
    const Eigen::Quaternion<T> qa_inv = qa.conjugate();
    const Eigen::Matrix<T, 3, 1> t_ab = qa_inv * (pb - pa);
    const Eigen::Quaternion<T> q_ab = qa_inv * qb;
    const Eigen::Quaternion<T> dq = q_meas.template cast<T>().conjugate() * q_ab;
    Eigen::Map<Eigen::Matrix<T, 6, 1>> r(residual);
    r.template head<3>() = (t_ab - t_meas.template cast<T>()) * T(w_t);
    r.template tail<3>() = dq.vec() * T(2.0 * w_r);
    return true;
  }

  Eigen::Vector3d t_meas;
  Eigen::Quaterniond q_meas;
  double w_t, w_r;
};

}  // namespace

PoseGraph::PoseGraph(PoseGraphConfig config) : config_(std::move(config)) {}

void PoseGraph::check(std::size_t i, const char* what) const {
  if (i >= poses_.size())
    throw InputError(std::string("PoseGraph::") + what + ": pose " + std::to_string(i) + " does not exist (" +
                     std::to_string(poses_.size()) + " poses)");
}

std::size_t PoseGraph::add_pose(const Pose& initial) {
  poses_.push_back({});
  fixed_.push_back(0);
  set_pose(poses_.size() - 1, initial);
  return poses_.size() - 1;
}

std::size_t PoseGraph::add_pose_with_odometry(const Pose& T_prev_new) {
  if (poses_.empty()) throw InputError("PoseGraph::add_pose_with_odometry: the graph has no pose yet");
  const std::size_t prev = poses_.size() - 1;
  const std::size_t i = add_pose(pose(prev) * T_prev_new);
  add_odometry(prev, i, T_prev_new);
  return i;
}

void PoseGraph::add_odometry(std::size_t from, std::size_t to, const Pose& T) {
  check(from, "add_odometry");
  check(to, "add_odometry");
  edges_.push_back({from, to, T, false});
}

void PoseGraph::add_loop_closure(std::size_t from, std::size_t to, const Pose& T) {
  check(from, "add_loop_closure");
  check(to, "add_loop_closure");
  edges_.push_back({from, to, T, true});
  ++num_loops_;
}

void PoseGraph::set_fixed(std::size_t i, bool fixed) {
  check(i, "set_fixed");
  fixed_[i] = fixed ? 1 : 0;
}

Pose PoseGraph::pose(std::size_t i) const {
  check(i, "pose");
  const State& s = poses_[i];
  Pose p = Pose::Identity();
  p.linear() = Eigen::Quaterniond(s.q[3], s.q[0], s.q[1], s.q[2]).normalized().toRotationMatrix();
  p.translation() = Eigen::Vector3d(s.t[0], s.t[1], s.t[2]);
  return p;
}

PoseList PoseGraph::poses() const {
  PoseList out;
  out.reserve(poses_.size());
  for (std::size_t i = 0; i < poses_.size(); ++i) out.push_back(pose(i));
  return out;
}

void PoseGraph::set_pose(std::size_t i, const Pose& p) {
  check(i, "set_pose");
  const Eigen::Quaterniond q(p.rotation());
  State& s = poses_[i];
  for (int d = 0; d < 3; ++d) s.t[d] = p.translation()[d];
  s.q[0] = q.x();
  s.q[1] = q.y();
  s.q[2] = q.z();
  s.q[3] = q.w();
}

PoseGraphSummary PoseGraph::optimize() {
  for (PoseGraphEdge& e : edges_) e.rejected = false;
  // The first solve is always Huber (bounded but non-vanishing influence): Cauchy's influence
  // vanishes for large residuals, so from an odometry estimate that drifted by many sigmas it
  // would ignore the very closures that correct it, and without a robust loss a wrong closure
  // drags its neighbours along, so that its residual no longer stands out.
  const bool two_solves = config_.reject_outliers || config_.robust_loss == "cauchy";
  if (!two_solves) return solve(config_.robust_loss);
  PoseGraphSummary first = solve("huber");
  if (config_.reject_outliers) {
    // A wrong closure disagrees with the odometry and with the other closures, so after the
    // first solve its residual stands out; it is left out of the second solve. Every
    // optimize() starts again from all closures: later evidence can bring one back.
    std::vector<double> res;
    for (const PoseGraphEdge& e : edges_)
      if (e.loop_closure) res.push_back(closure_residual_m(e));
    if (!res.empty()) {
      std::vector<double> sorted = res;
      std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
      const double limit = std::max(config_.outlier_min_m, config_.outlier_ratio * sorted[sorted.size() / 2]);
      std::size_t k = 0;
      for (PoseGraphEdge& e : edges_)
        if (e.loop_closure) e.rejected = res[k++] > limit;
    }
  }
  PoseGraphSummary second = solve(config_.robust_loss);
  second.initial_cost = first.initial_cost;
  second.iterations += first.iterations;
  second.ms += first.ms;
  second.usable = first.usable && second.usable;
  second.rejected = num_rejected_closures();
  return second;
}

std::size_t PoseGraph::num_rejected_closures() const {
  return static_cast<std::size_t>(
      std::count_if(edges_.begin(), edges_.end(), [](const PoseGraphEdge& e) { return e.rejected; }));
}

double PoseGraph::closure_residual_m(const PoseGraphEdge& e) const {
  return (e.T_from_to.inverse() * pose(e.from).inverse() * pose(e.to)).translation().norm();
}

PoseGraphSummary PoseGraph::solve(const std::string& robust_loss) {
  PoseGraphSummary out;
  if (poses_.size() < 2 || edges_.empty()) {
    out.usable = true;
    return out;
  }
  const auto t0 = std::chrono::steady_clock::now();
  ceres::Problem problem;
  std::vector<std::uint8_t> in_problem(poses_.size(), 0);
  auto add_block = [&](std::size_t i) {
    if (in_problem[i]) return;
    in_problem[i] = 1;
    problem.AddParameterBlock(poses_[i].t, 3);
    problem.AddParameterBlock(poses_[i].q, 4, new ceres::EigenQuaternionManifold());
  };
  for (const PoseGraphEdge& e : edges_) {
    if (e.rejected) continue;
    add_block(e.from);
    add_block(e.to);
    const double step = e.T_from_to.translation().norm();
    const double st = e.loop_closure ? config_.loop_sigma_m
                                     : config_.odometry_sigma_m + config_.odometry_sigma_m_per_m * step;
    const double sr = e.loop_closure ? config_.loop_sigma_rad
                                     : config_.odometry_sigma_rad + config_.odometry_sigma_rad_per_m * step;
    auto* cost = new ceres::AutoDiffCostFunction<RelativePoseError, 6, 3, 4, 3, 4>(
        new RelativePoseError(e.T_from_to, st, sr));
    ceres::LossFunction* loss = nullptr;
    if (e.loop_closure) {
      if (robust_loss == "cauchy") loss = new ceres::CauchyLoss(config_.robust_scale);
      else if (robust_loss == "huber") loss = new ceres::HuberLoss(config_.robust_scale);
    }
    problem.AddResidualBlock(cost, loss, poses_[e.from].t, poses_[e.from].q, poses_[e.to].t, poses_[e.to].q);
  }
  bool any_fixed = false;
  for (std::size_t i = 0; i < poses_.size(); ++i)
    if (fixed_[i] && in_problem[i]) {
      problem.SetParameterBlockConstant(poses_[i].t);
      problem.SetParameterBlockConstant(poses_[i].q);
      any_fixed = true;
    }
  if (!any_fixed) {
    for (std::size_t i = 0; i < poses_.size(); ++i)
      if (in_problem[i]) {
        problem.SetParameterBlockConstant(poses_[i].t);
        problem.SetParameterBlockConstant(poses_[i].q);
        break;
      }
  }
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  options.max_num_iterations = config_.max_iterations;
  options.num_threads = config_.threads;
  options.logging_type = ceres::SILENT;
  options.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  out.iterations = static_cast<int>(summary.iterations.size());
  out.initial_cost = summary.initial_cost;
  out.final_cost = summary.final_cost;
  out.usable = summary.IsSolutionUsable();
  out.report = summary.BriefReport();
  out.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  for (State& s : poses_) {
    Eigen::Map<Eigen::Quaterniond> q(s.q);
    q.normalize();
  }
  return out;
}

}  // namespace segmap::localization
