#pragma once
// Small pose helpers shared by the localization components (kept out of types.hpp, which every
// file includes).

#include <cmath>
#include <string>

#include "segmap/common/types.hpp"

namespace segmap {

/// Angle of the rotation between two poses' orientations [deg].
inline double rotation_angle_deg(const Pose& a, const Pose& b) {
  return Eigen::AngleAxisd((a.inverse() * b).rotation()).angle() * 180.0 / 3.14159265358979323846;
}

/// Why a 3x4 [R | t] read from a file is not a rigid transform, or "" when it is one: every value
/// finite, R orthonormal (max |R^T R - I| <= 1e-4, what 7 printed digits keep), det R = +1 (no
/// reflection), |t| <= 1e7 m (a position on Earth, not an overflow).
inline std::string rigid_transform_problem(const Eigen::Matrix<double, 3, 4>& m) {
  if (!m.allFinite()) return "it has a non-finite value";
  const Eigen::Matrix3d R = m.leftCols<3>();
  const double err = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (err > 1e-4)
    return "its rotation is not a rotation (max |R^T R - I| = " + std::to_string(err) +
           "; a scaled or zero matrix?)";
  if (R.determinant() < 0) return "its rotation is a reflection (det R = -1)";
  const double t = m.col(3).norm();
  if (t > 1e7) return "its translation of " + std::to_string(t) + " m is not plausible";
  return {};
}

}  // namespace segmap

namespace segmap {

/// Twist of a rigid transform, (v, w): translation part first. se3_exp(se3_log(T)) = T for rotation
/// angles below pi; se3_exp(s * se3_log(T)) moves along the screw motion of T, s = 0 the identity,
/// s = 1 T itself (the constant-velocity interpolation of a motion).
inline Eigen::Matrix<double, 6, 1> se3_log(const Pose& T) {
  const Eigen::AngleAxisd aa(T.rotation());
  const double th = aa.angle();
  const Eigen::Vector3d w = aa.axis() * th;
  Eigen::Matrix3d W;
  W << 0, -w.z(), w.y(), w.z(), 0, -w.x(), -w.y(), w.x(), 0;
  // V^-1 = I - W/2 + (1 - th sin th / (2 (1 - cos th))) / th^2 W^2; its series below 1e-4 rad.
  const double c = th < 1e-4 ? 1.0 / 12.0 : (1.0 - th * std::sin(th) / (2.0 * (1.0 - std::cos(th)))) / (th * th);
  const Eigen::Matrix3d Vinv = Eigen::Matrix3d::Identity() - 0.5 * W + c * W * W;
  Eigen::Matrix<double, 6, 1> xi;
  xi << Vinv * T.translation(), w;
  return xi;
}

inline Pose se3_exp(const Eigen::Matrix<double, 6, 1>& xi) {
  const Eigen::Vector3d v = xi.head<3>(), w = xi.tail<3>();
  const double th = w.norm();
  Eigen::Matrix3d W;
  W << 0, -w.z(), w.y(), w.z(), 0, -w.x(), -w.y(), w.x(), 0;
  double a, b;  // V = I + a W + b W^2
  if (th < 1e-4) {
    a = 0.5 - th * th / 24.0;
    b = 1.0 / 6.0 - th * th / 120.0;
  } else {
    a = (1.0 - std::cos(th)) / (th * th);
    b = (th - std::sin(th)) / (th * th * th);
  }
  Pose T = Pose::Identity();
  T.linear() = th < 1e-12 ? Eigen::Matrix3d::Identity() : Eigen::AngleAxisd(th, w / th).toRotationMatrix();
  T.translation() = (Eigen::Matrix3d::Identity() + a * W + b * W * W) * v;
  return T;
}

}  // namespace segmap
