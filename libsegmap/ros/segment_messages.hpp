#pragma once
// The "segment cloud" and "constraint cloud" layouts of segmap_node's ~segments_out and segmap_map_node's
// ~constraints (docs/ros.md, "Robots on separate machines"): sensor_msgs/PointCloud2 messages, one "point" per
// segment or per constraint, so that no custom message type is needed. Encoded and decoded here without ROS
// (io/point_cloud2.hpp's PointField2 / PointCloud2View conventions: fields found by name, little-endian, dense,
// one row), so that the layout lives in one place and is unit-tested without ROS.
//
// Segment cloud (point_step 64 + 4 D bytes; header.frame_id the robot's odometry frame, header.stamp the scan's):
//   offset  field            type     count
//        0  x y z            float32  1 each  centroid in the robot's odometry frame
//       12  id_hi id_lo      uint32   1 each  the segment's 64-bit map id (high and low 32 bits)
//       20  frame            uint32   1       frame index of the scan that described it (the robot's numbering)
//       24  time             float64  1       that scan's time [s since the robot's first scan]
//       32  tx ty tz         float32  1 each  that scan's odometry pose (sensor in the odometry frame)
//       44  qx qy qz qw      float32  1 each
//       60  robot            uint16   1       the robot's ~robot_id
//       62  semantic_class   int16    1       -1 unknown
//       64  descriptor       float32  D       the descriptor d0..dD-1 (float values; an int8 map's are decoded)
// The descriptor is ONE field of count D (PointField.count), not D fields d0..dD-1: each PointField costs
// 13 bytes + its name in every message, which for D = 64 would be about 1 kB a message, more than the segments.
//
// Constraint cloud (point_step 128; header.frame_id robot_a's odometry frame, header.stamp the query scan's):
//        0  robot_a robot_b  uint16   1 each  anchor robot (whose map matched), query robot
//        4  frame_a frame_b  uint32   1 each  anchor scan (median frame of the matched segments), query scan
//       12  inliers          uint32   1       clique size
//       16  ftx fty ftz fqx fqy fqz fqw  float64  T_frames: robot_b's odometry frame -> robot_a's
//       72  tx ty tz qx qy qz qw         float64  T_ab = O_a^-1 T_frames O_b (relative pose of the two scans)

#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "segmap/common/error.hpp"
#include "segmap/common/types.hpp"
#include "segmap/io/point_cloud2.hpp"

namespace segmap::ros_node {

/// One segment of a segment cloud.
struct SegmentRecord {
  Eigen::Vector3f centroid = Eigen::Vector3f::Zero();
  std::uint64_t id = 0;
  std::uint32_t frame = 0;
  double time = 0.0;
  Pose T_odom_sensor = Pose::Identity();  ///< the describing scan's odometry pose (float32 on the wire)
  std::uint16_t robot = 0;
  std::int16_t semantic_class = -1;
  Eigen::VectorXf descriptor;
};

/// One accepted inter-robot constraint.
struct ConstraintRecord {
  std::uint16_t robot_a = 0, robot_b = 0;
  std::uint32_t frame_a = 0, frame_b = 0, inliers = 0;
  Pose T_frames = Pose::Identity();  ///< robot_b's odometry frame -> robot_a's
  Pose T_ab = Pose::Identity();
};

namespace detail {
using io::PointField2;
using io::PointFieldType;

inline PointField2 field(const std::string& name, std::uint32_t offset, PointFieldType t, std::uint32_t count = 1) {
  return {name, offset, static_cast<std::uint8_t>(t), count};
}
template <class T>
inline void put(std::uint8_t* p, std::uint32_t off, T v) {
  std::memcpy(p + off, &v, sizeof(T));
}
template <class T>
inline T get(const std::uint8_t* p, std::uint32_t off) {
  T v;
  std::memcpy(&v, p + off, sizeof(T));
  return v;
}

/// Checks that `cloud` has exactly the fields of `want` (by name, offset, type, count) and returns its width.
inline std::size_t check_layout(const io::PointCloud2View& cloud, const std::vector<PointField2>& want,
                                std::uint32_t point_step, const std::string& where, const std::string& what) {
  if (cloud.is_bigendian) throw InputError(where + ": big-endian " + what);
  for (const auto& w : want) {
    const PointField2* f = nullptr;
    for (const auto& c : cloud.fields)
      if (c.name == w.name) f = &c;
    if (!f) throw InputError(where + ": not a " + what + ": no field '" + w.name + "' (docs/ros.md)");
    if (f->offset != w.offset || f->datatype != w.datatype || f->count != w.count)
      throw InputError(where + ": " + what + " field '" + w.name + "' at offset " + std::to_string(f->offset) +
                       ", type " + std::to_string(f->datatype) + ", count " + std::to_string(f->count) +
                       "; expected offset " + std::to_string(w.offset) + ", type " + std::to_string(w.datatype) +
                       ", count " + std::to_string(w.count));
  }
  if (cloud.point_step != point_step)
    throw InputError(where + ": " + what + " point_step " + std::to_string(cloud.point_step) + ", expected " +
                     std::to_string(point_step));
  const std::size_t n = std::size_t(cloud.width) * cloud.height;
  if (cloud.data_size != n * point_step || (n > 0 && !cloud.data))
    throw InputError(where + ": " + what + " of " + std::to_string(n) + " points holds " + std::to_string(cloud.data_size) +
                     " bytes, expected " + std::to_string(n * point_step));
  return n;
}

inline Pose pose_from(double tx, double ty, double tz, double qx, double qy, double qz, double qw, const std::string& where) {
  const double norm = std::sqrt(qx * qx + qy * qy + qz * qz + qw * qw);
  if (!std::isfinite(tx + ty + tz + norm) || std::abs(norm - 1.0) > 1e-3)
    throw InputError(where + ": a pose is non-finite or its quaternion is not of unit length");
  Pose P = Pose::Identity();
  P.linear() = Eigen::Quaterniond(qw / norm, qx / norm, qy / norm, qz / norm).toRotationMatrix();
  P.translation() = Eigen::Vector3d(tx, ty, tz);
  return P;
}
}  // namespace detail

inline std::uint32_t segment_point_step(int dim) { return 64 + 4 * static_cast<std::uint32_t>(dim); }

inline std::vector<io::PointField2> segment_cloud_fields(int dim) {
  using detail::field;
  using T = io::PointFieldType;
  return {field("x", 0, T::kFloat32),       field("y", 4, T::kFloat32),      field("z", 8, T::kFloat32),
          field("id_hi", 12, T::kUint32),   field("id_lo", 16, T::kUint32),  field("frame", 20, T::kUint32),
          field("time", 24, T::kFloat64),   field("tx", 32, T::kFloat32),    field("ty", 36, T::kFloat32),
          field("tz", 40, T::kFloat32),     field("qx", 44, T::kFloat32),    field("qy", 48, T::kFloat32),
          field("qz", 52, T::kFloat32),     field("qw", 56, T::kFloat32),    field("robot", 60, T::kUint16),
          field("semantic_class", 62, T::kInt16), field("descriptor", 64, T::kFloat32, static_cast<std::uint32_t>(dim))};
}

/// The segments as a segment cloud (all descriptors of dimension `dim`; throws InputError otherwise).
inline io::EncodedPointCloud2 encode_segment_cloud(const std::vector<SegmentRecord>& segments, int dim) {
  io::EncodedPointCloud2 out;
  out.fields = segment_cloud_fields(dim);
  out.point_step = segment_point_step(dim);
  out.data.assign(segments.size() * out.point_step, 0);
  for (std::size_t i = 0; i < segments.size(); ++i) {
    const SegmentRecord& s = segments[i];
    if (s.descriptor.size() != dim)
      throw InputError("segment cloud: segment " + std::to_string(s.id) + " has a " + std::to_string(s.descriptor.size()) +
                       "-value descriptor, the cloud " + std::to_string(dim));
    std::uint8_t* p = out.data.data() + i * out.point_step;
    using detail::put;
    put<float>(p, 0, s.centroid.x()), put<float>(p, 4, s.centroid.y()), put<float>(p, 8, s.centroid.z());
    put<std::uint32_t>(p, 12, static_cast<std::uint32_t>(s.id >> 32));
    put<std::uint32_t>(p, 16, static_cast<std::uint32_t>(s.id & 0xffffffffu));
    put<std::uint32_t>(p, 20, s.frame);
    put<double>(p, 24, s.time);
    const Eigen::Quaterniond q(s.T_odom_sensor.linear());
    const Eigen::Vector3d t = s.T_odom_sensor.translation();
    put<float>(p, 32, float(t.x())), put<float>(p, 36, float(t.y())), put<float>(p, 40, float(t.z()));
    put<float>(p, 44, float(q.x())), put<float>(p, 48, float(q.y())), put<float>(p, 52, float(q.z()));
    put<float>(p, 56, float(q.w()));
    put<std::uint16_t>(p, 60, s.robot);
    put<std::int16_t>(p, 62, s.semantic_class);
    std::memcpy(p + 64, s.descriptor.data(), sizeof(float) * static_cast<std::size_t>(dim));
  }
  return out;
}

/// The descriptor dimension a segment cloud declares (its `descriptor` field's count); throws InputError without one.
inline int segment_cloud_dim(const io::PointCloud2View& cloud, const std::string& where) {
  for (const auto& f : cloud.fields)
    if (f.name == "descriptor") return static_cast<int>(f.count);
  throw InputError(where + ": not a segment cloud: no field 'descriptor' (docs/ros.md)");
}

/// A segment cloud's segments. Throws InputError starting with `where` on another layout, a size that does not
/// match, a non-finite value or a pose whose quaternion is more than 1e-3 off unit length (closer: normalised).
inline std::vector<SegmentRecord> decode_segment_cloud(const io::PointCloud2View& cloud, const std::string& where) {
  const int dim = segment_cloud_dim(cloud, where);
  if (dim < 1 || dim > 100000) throw InputError(where + ": segment cloud descriptor count " + std::to_string(dim));
  const std::size_t n = detail::check_layout(cloud, segment_cloud_fields(dim), segment_point_step(dim), where, "segment cloud");
  std::vector<SegmentRecord> out(n);
  using detail::get;
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint8_t* p = cloud.data + i * cloud.point_step;
    SegmentRecord& s = out[i];
    s.centroid = Eigen::Vector3f(get<float>(p, 0), get<float>(p, 4), get<float>(p, 8));
    s.id = (std::uint64_t{get<std::uint32_t>(p, 12)} << 32) | get<std::uint32_t>(p, 16);
    s.frame = get<std::uint32_t>(p, 20);
    s.time = get<double>(p, 24);
    const std::string seg = where + ": segment " + std::to_string(i);
    s.T_odom_sensor = detail::pose_from(get<float>(p, 32), get<float>(p, 36), get<float>(p, 40), get<float>(p, 44),
                                        get<float>(p, 48), get<float>(p, 52), get<float>(p, 56), seg);
    s.robot = get<std::uint16_t>(p, 60);
    s.semantic_class = get<std::int16_t>(p, 62);
    s.descriptor.resize(dim);
    std::memcpy(s.descriptor.data(), p + 64, sizeof(float) * static_cast<std::size_t>(dim));
    if (!s.centroid.allFinite() || !std::isfinite(s.time) || !s.descriptor.allFinite())
      throw InputError(seg + ": a non-finite centroid, time or descriptor value");
  }
  return out;
}

inline constexpr std::uint32_t kConstraintPointStep = 128;

inline std::vector<io::PointField2> constraint_cloud_fields() {
  using detail::field;
  using T = io::PointFieldType;
  std::vector<io::PointField2> f{field("robot_a", 0, T::kUint16), field("robot_b", 2, T::kUint16),
                                 field("frame_a", 4, T::kUint32), field("frame_b", 8, T::kUint32),
                                 field("inliers", 12, T::kUint32)};
  const char* names[14] = {"ftx", "fty", "ftz", "fqx", "fqy", "fqz", "fqw", "tx", "ty", "tz", "qx", "qy", "qz", "qw"};
  for (std::uint32_t i = 0; i < 14; ++i) f.push_back(field(names[i], 16 + 8 * i, T::kFloat64));
  return f;
}

inline io::EncodedPointCloud2 encode_constraint_cloud(const std::vector<ConstraintRecord>& cs) {
  io::EncodedPointCloud2 out;
  out.fields = constraint_cloud_fields();
  out.point_step = kConstraintPointStep;
  out.data.assign(cs.size() * out.point_step, 0);
  using detail::put;
  for (std::size_t i = 0; i < cs.size(); ++i) {
    std::uint8_t* p = out.data.data() + i * out.point_step;
    const ConstraintRecord& c = cs[i];
    put<std::uint16_t>(p, 0, c.robot_a), put<std::uint16_t>(p, 2, c.robot_b);
    put<std::uint32_t>(p, 4, c.frame_a), put<std::uint32_t>(p, 8, c.frame_b), put<std::uint32_t>(p, 12, c.inliers);
    std::uint32_t off = 16;
    for (const Pose* P : {&c.T_frames, &c.T_ab}) {
      const Eigen::Quaterniond q(P->linear());
      const double v[7] = {P->translation().x(), P->translation().y(), P->translation().z(), q.x(), q.y(), q.z(), q.w()};
      for (double x : v) put<double>(p, off, x), off += 8;
    }
  }
  return out;
}

inline std::vector<ConstraintRecord> decode_constraint_cloud(const io::PointCloud2View& cloud, const std::string& where) {
  const std::size_t n = detail::check_layout(cloud, constraint_cloud_fields(), kConstraintPointStep, where, "constraint cloud");
  std::vector<ConstraintRecord> out(n);
  using detail::get;
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint8_t* p = cloud.data + i * cloud.point_step;
    ConstraintRecord& c = out[i];
    c.robot_a = get<std::uint16_t>(p, 0), c.robot_b = get<std::uint16_t>(p, 2);
    c.frame_a = get<std::uint32_t>(p, 4), c.frame_b = get<std::uint32_t>(p, 8), c.inliers = get<std::uint32_t>(p, 12);
    std::uint32_t off = 16;
    for (Pose* P : {&c.T_frames, &c.T_ab}) {
      double v[7];
      for (double& x : v) x = get<double>(p, off), off += 8;
      *P = detail::pose_from(v[0], v[1], v[2], v[3], v[4], v[5], v[6], where + ": constraint " + std::to_string(i));
    }
  }
  return out;
}

}  // namespace segmap::ros_node
