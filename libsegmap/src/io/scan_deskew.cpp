#include "segmap/io/scan_deskew.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "segmap/common/error.hpp"
#include "segmap/common/pose_math.hpp"

namespace segmap::io {

std::vector<float> revolution_times_from_azimuth(const PointCloud& points) {
  std::vector<float> t(points.size());
  constexpr float kInvPi = 0.318309886183790671538f;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const PointXYZI& p = points[i];
    t[i] = (p.x == 0.f && p.y == 0.f) ? 0.5f : 0.5f * (1.f - std::atan2(p.y, p.x) * kInvPi);
  }
  return t;
}

void deskew_scan(PointCloud& points, const std::vector<float>& times, const Pose& revolution_motion) {
  if (times.size() != points.size())
    throw InputError("deskew_scan: " + std::to_string(times.size()) + " point times for " +
                     std::to_string(points.size()) + " points");
  if (!revolution_motion.matrix().allFinite()) throw InputError("deskew_scan: the revolution motion is not finite");
  const Eigen::Matrix<double, 6, 1> xi = se3_log(revolution_motion);
  if (xi.norm() < 1e-12) return;
  // Transforms at tau = k / kBins over the times present (within [-1, 2]: a sensor's times may lie a
  // little outside the revolution), by compounding one step (double precision: 1e-12 after 12k steps);
  // times beyond that range are computed per point.
  constexpr int kBins = 4096;
  constexpr float kLo = -1.f, kHi = 2.f;
  float lo = kHi, hi = kLo;
  for (float tau : times)
    if (tau >= kLo && tau <= kHi) lo = std::min(lo, tau), hi = std::max(hi, tau);
  const long k0 = lo <= hi ? std::lround(lo * kBins) : 0, k1 = lo <= hi ? std::lround(hi * kBins) : -1;
  std::vector<Eigen::Matrix<float, 3, 4>> table(static_cast<std::size_t>(k1 - k0 + 1));
  Pose T = se3_exp((static_cast<double>(k0) / kBins - 0.5) * xi);
  const Pose step = se3_exp(xi / kBins);
  for (std::size_t k = 0; k < table.size(); ++k, T = T * step) table[k] = T.matrix().topRows<3>().cast<float>();
  for (std::size_t i = 0; i < points.size(); ++i) {
    PointXYZI& p = points[i];
    const float tau = times[i];
    Eigen::Matrix<float, 3, 4> m;
    if (tau >= kLo && tau <= kHi) {
      m = table[static_cast<std::size_t>(std::lround(tau * kBins) - k0)];
    } else if (std::isfinite(tau)) {
      m = se3_exp((static_cast<double>(tau) - 0.5) * xi).matrix().topRows<3>().cast<float>();
    } else {
      throw InputError("deskew_scan: point " + std::to_string(i) + " has a non-finite time");
    }
    const Eigen::Vector3f q = m.leftCols<3>() * Eigen::Vector3f(p.x, p.y, p.z) + m.col(3);
    p.x = q.x(), p.y = q.y(), p.z = q.z();
  }
}

Pose revolution_motion(const Pose& T_a, const Pose& T_b, double dt_s, double revolution_s) {
  if (!(dt_s > 0) || !std::isfinite(dt_s))
    throw InputError("revolution_motion: scans " + std::to_string(dt_s) + " s apart (times must increase)");
  return se3_exp(se3_log(T_a.inverse() * T_b) * (revolution_s / dt_s));
}

}  // namespace segmap::io
