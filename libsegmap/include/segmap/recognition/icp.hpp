#pragma once
// Point-to-point ICP (nanoflann kd-tree on the target, Umeyama per iteration), used to
// refine a localization on the points of the matched segments.

#include <vector>

#include <Eigen/Core>

#include "segmap/common/types.hpp"

namespace segmap::recognition {

struct IcpConfig {
  bool enabled = false;
  int max_iterations = 30;
  double max_correspondence_m = 1.0;
  double convergence_m = 1e-4;

  template <class V>
  void visit(V& v) {
    v.field("enabled", enabled, "Refine each localization by ICP on the points of the matched segments.");
    v.field("max_iterations", max_iterations, "ICP iterations at most.", {1, 1000});
    v.field("max_correspondence_m", max_correspondence_m,
            "Point pairs farther apart than this are ignored [m].", {0.01, 100.0});
    v.field("convergence_m", convergence_m,
            "Stop when an iteration moves the source by less than this [m].", {0.0, 1.0});
  }
};

struct IcpResult {
  Pose T = Pose::Identity();  ///< maps source points onto the target
  int iterations = 0;
  std::size_t inliers = 0;    ///< pairs within max_correspondence_m at the end
  double rms_m = 0.0;         ///< over those pairs
  bool converged = false;
};

/// Aligns `source` onto `target` starting from `initial`. Fewer than 3 pairs in range
/// leaves the initial guess (converged = false).
IcpResult icp_point_to_point(const std::vector<Eigen::Vector3f>& source,
                             const std::vector<Eigen::Vector3f>& target, const Pose& initial,
                             const IcpConfig& config);

}  // namespace segmap::recognition
