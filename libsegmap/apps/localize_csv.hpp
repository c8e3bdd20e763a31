#pragma once
// segmap-localize's CSV helpers shared by its modes.

#include <cmath>
#include <cstdio>
#include <sstream>

#include "segmap/common/types.hpp"
#include "segmap/recognition/segment_map.hpp"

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

/// summary.yaml's `map_descriptor_storage` line: how the map holds its descriptors and, int8,
/// how many values were clamped (a nonzero count says some descriptors are wrong beyond the bound).
inline std::string descriptor_storage_yaml(const recognition::SegmentMap& map) {
  const recognition::DescriptorIndex& d = map.descriptors();
  std::ostringstream os;
  os << "map_descriptor_storage: {storage: " << (d.int8() ? "int8" : "float")
     << ", bytes_per_descriptor: " << d.bytes_per_descriptor();
  if (d.int8())
    os << ", quantised: " << (d.quantised() ? "true" : "false") << ", values_clamped: " << d.values_clamped()
       << ", refits: " << d.refits() << ", error_bound: " << (d.quantised() ? d.quantiser().error_bound() : 0.f);
  os << "}\n";
  return os.str();
}

}  // namespace segmap::app
