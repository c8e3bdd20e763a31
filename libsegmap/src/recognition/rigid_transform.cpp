#include "segmap/recognition/rigid_transform.hpp"

#include <cmath>
#include <string>

#include <Eigen/Geometry>

#include "segmap/common/error.hpp"

namespace segmap::recognition {

Pose estimate_rigid_transform(const Point3List& src, const Point3List& dst) {
  if (src.size() != dst.size() || src.size() < 3)
    throw InputError("estimate_rigid_transform: needs at least 3 matched pairs, got " +
                     std::to_string(src.size()) + " and " + std::to_string(dst.size()));
  Eigen::Matrix3Xd a(3, static_cast<Eigen::Index>(src.size())), b(3, static_cast<Eigen::Index>(dst.size()));
  for (std::size_t i = 0; i < src.size(); ++i) {
    a.col(static_cast<Eigen::Index>(i)) = src[i];
    b.col(static_cast<Eigen::Index>(i)) = dst[i];
  }
  Pose T = Pose::Identity();
  T.matrix() = Eigen::umeyama(a, b, /*with_scaling=*/false);
  return T;
}

double rms_residual(const Pose& T, const Point3List& src, const Point3List& dst) {
  if (src.empty() || src.size() != dst.size()) return 0.0;
  double s = 0;
  for (std::size_t i = 0; i < src.size(); ++i) s += (dst[i] - T * src[i]).squaredNorm();
  return std::sqrt(s / static_cast<double>(src.size()));
}

}  // namespace segmap::recognition
