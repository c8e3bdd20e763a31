#pragma once
// segmap-localize's CSV helpers shared by its modes.

#include <cmath>
#include <cstdio>
#include <sstream>

#include "segmap/common/types.hpp"

namespace segmap::app {

/// Rotation angle of a^-1 b [deg].
inline double yaw_deg(const Pose& a, const Pose& b) {
  const Eigen::AngleAxisd aa((a.inverse() * b).rotation());
  return aa.angle() * 180.0 / M_PI;
}

/// `x,y,z,qx,qy,qz,qw` of a pose.
inline void pose_cols(std::ostringstream& os, const Pose& p) {
  const Eigen::Quaterniond q(p.rotation());
  char buf[256];
  std::snprintf(buf, sizeof(buf), "%.4f,%.4f,%.4f,%.6f,%.6f,%.6f,%.6f", p.translation().x(), p.translation().y(),
                p.translation().z(), q.x(), q.y(), q.z(), q.w());
  os << buf;
}

}  // namespace segmap::app
