#pragma once
// SE(3) pose graph: odometry edges plus loop-closure constraints, optimised with Ceres
// (Ceres stays out of this header). Poses are a translation and a unit quaternion;
// the residual of an edge i -> j with measurement T_ij is
//   [ R_i^T (t_j - t_i) - t_ij ;  2 vec(q_ij^-1 q_i^-1 q_j) ]
// whitened by the edge's sigmas. Loop closures go through a robust loss and, by default, a
// second solve without the closures whose residuals stand out, so that a wrong closure
// cannot pull the trajectory apart. optimize() can be called again whenever
// closures arrive: it starts from the current estimates (poses added since are placed
// by composing their odometry onto the optimised predecessor).

#include <cstdint>
#include <string>
#include <vector>

#include "segmap/common/types.hpp"

namespace segmap::localization {

struct PoseGraphConfig {
  // Odometry edge over a step of length d: sigma = floor + per_m * d (a stopped car does not
  // drift). The original used per-step constants, 0.05 m and 0.005 rad: at 1.5 m per scan that
  // trusts the odometry's heading some 30x less than its position, so the pose graph took each
  // closure's heading, the weakest part of an alignment of 7-11 segment centroids (1-2 deg off),
  // and bent the rest of the drive with it, so that the loop-closed trajectory could come out worse
  // than the odometry; with these defaults it is as good as perfect closures at the same scan pairs
  // make it. docs/localization.md, "Pose graph: noise model and outliers".
  double odometry_sigma_m = 0.01;
  double odometry_sigma_m_per_m = 0.05;
  double odometry_sigma_rad = 5e-5;
  double odometry_sigma_rad_per_m = 2e-4;
  double loop_sigma_m = 0.05;
  double loop_sigma_rad = 0.05;
  std::string robust_loss = "huber";
  bool reject_outliers = true;
  double outlier_ratio = 5.0;
  double outlier_min_m = 1.0;
  double robust_scale = 1.0;
  int max_iterations = 100;
  int threads = 1;

  template <class V>
  void visit(V& v) {
    v.field("odometry_sigma_m", odometry_sigma_m,
            "Standard deviation of an odometry edge's translation at standstill [m].", {1e-6, 100.0});
    v.field("odometry_sigma_m_per_m", odometry_sigma_m_per_m,
            "Added translation standard deviation per metre of the edge's step [m/m].", {0.0, 10.0});
    v.field("odometry_sigma_rad", odometry_sigma_rad,
            "Standard deviation of an odometry edge's rotation at standstill [rad].", {1e-8, 10.0});
    v.field("odometry_sigma_rad_per_m", odometry_sigma_rad_per_m,
            "Added rotation standard deviation per metre of the edge's step [rad/m].", {0.0, 10.0});
    v.field("loop_sigma_m", loop_sigma_m, "Standard deviation of a loop closure's translation [m] (original: 0.05).",
            {1e-6, 100.0});
    v.field("loop_sigma_rad", loop_sigma_rad,
            "Standard deviation of a loop closure's rotation [rad] (original: 0.015; a heading from 7-11 segment "
            "centroids is good to 1-2 deg, so 0.05).",
            {1e-7, 10.0});
    v.choice("robust_loss", robust_loss, {"huber", "cauchy", "none"},
             "Robust loss on loop closures. cauchy (the original's) is solved after a Huber warm start, and can "
             "still ignore true closures when the odometry drifted by many sigmas.");
    v.field("robust_scale", robust_scale, "Scale of the robust loss, in whitened units (sigmas).", {1e-3, 1e6});
    v.field("reject_outliers", reject_outliers,
            "Solve twice: closures whose translation residual after the first solve exceeds outlier_ratio x the "
            "median closure residual (and outlier_min_m) are left out of the second.");
    v.field("outlier_ratio", outlier_ratio, "Outlier limit as a multiple of the median closure residual.",
            {1.0, 1e6});
    v.field("outlier_min_m", outlier_min_m, "A closure with a residual below this [m] is never rejected.",
            {0.0, 1e6});
    v.field("max_iterations", max_iterations, "Levenberg-Marquardt iterations per optimisation.", {1, 10000});
    v.field("threads", threads, "Threads Ceres may use.", {1, 64});
  }
};

struct PoseGraphEdge {
  std::size_t from = 0, to = 0;
  Pose T_from_to = Pose::Identity();  ///< measured pose of `to` in the frame of `from`
  bool loop_closure = false;
  bool rejected = false;  ///< loop closure left out of the last optimisation as an outlier
};

struct PoseGraphSummary {
  int iterations = 0;
  double initial_cost = 0, final_cost = 0;
  double ms = 0;
  bool usable = false;
  std::size_t rejected = 0;  ///< loop closures left out as outliers
  std::string report;  ///< Ceres' one-line summary
};

class PoseGraph {
 public:
  explicit PoseGraph(PoseGraphConfig config = {});

  /// Appends a pose with an initial estimate; returns its index.
  std::size_t add_pose(const Pose& initial);
  /// Appends a pose linked to the previous one by an odometry edge; its initial estimate is
  /// the previous estimate composed with `T_prev_new`.
  std::size_t add_pose_with_odometry(const Pose& T_prev_new);
  void add_odometry(std::size_t from, std::size_t to, const Pose& T_from_to);
  void add_loop_closure(std::size_t from, std::size_t to, const Pose& T_from_to);
  /// Pose 0 is held fixed unless another pose is.
  void set_fixed(std::size_t index, bool fixed = true);

  PoseGraphSummary optimize();

  std::size_t size() const { return poses_.size(); }
  std::size_t num_loop_closures() const { return num_loops_; }
  /// Loop closures left out of the last optimisation as outliers (reject_outliers).
  std::size_t num_rejected_closures() const;
  const std::vector<PoseGraphEdge>& edges() const { return edges_; }
  Pose pose(std::size_t index) const;
  PoseList poses() const;
  /// Replaces an estimate (e.g. to re-seed).
  void set_pose(std::size_t index, const Pose& p);

 private:
  struct State {
    double t[3];
    double q[4];  // x y z w (Eigen's storage order)
  };
  void check(std::size_t i, const char* what) const;
  PoseGraphSummary solve(const std::string& robust_loss);
  double closure_residual_m(const PoseGraphEdge& e) const;
  PoseGraphConfig config_;
  std::vector<State> poses_;
  std::vector<std::uint8_t> fixed_;
  std::vector<PoseGraphEdge> edges_;
  std::size_t num_loops_ = 0;
};

}  // namespace segmap::localization
