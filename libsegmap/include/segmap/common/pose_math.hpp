#pragma once
// Small pose helpers shared by the localization components (kept out of types.hpp, which every
// file includes).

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
