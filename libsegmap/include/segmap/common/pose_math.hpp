#pragma once
// Small pose helpers shared by the localization components (kept out of types.hpp, which every
// file includes).

#include "segmap/common/types.hpp"

namespace segmap {

/// Angle of the rotation between two poses' orientations [deg].
inline double rotation_angle_deg(const Pose& a, const Pose& b) {
  return Eigen::AngleAxisd((a.inverse() * b).rotation()).angle() * 180.0 / 3.14159265358979323846;
}

}  // namespace segmap
