#pragma once
// segmap_node: segmap's types to and from ROS messages (header only; included by the node and its test).

#include <cmath>
#include <optional>
#include <string>

#include <geometry_msgs/Pose.h>
#include <geometry_msgs/Transform.h>
#include <sensor_msgs/PointCloud2.h>

#include "segmap/common/types.hpp"
#include "segmap/io/point_cloud2.hpp"

namespace segmap::ros_node {

/// The rotation of a message's quaternion: as given when it is of unit length to 1e-12 (so that a pose
/// written from Eigen::Quaterniond comes back bit for bit), normalised up to 1e-3 off, else nullopt
/// (also for non-finite values).
inline std::optional<Eigen::Matrix3d> rotation_of(double x, double y, double z, double w) {
  if (!(std::isfinite(x) && std::isfinite(y) && std::isfinite(z) && std::isfinite(w))) return std::nullopt;
  Eigen::Quaterniond q(w, x, y, z);
  const double n = q.norm();
  if (std::abs(n - 1.0) > 1e-3) return std::nullopt;
  if (std::abs(n - 1.0) > 1e-12) q.normalize();
  return q.toRotationMatrix();
}

inline std::optional<Pose> to_pose(const geometry_msgs::Pose& m) {
  const auto R = rotation_of(m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w);
  if (!R || !std::isfinite(m.position.x) || !std::isfinite(m.position.y) || !std::isfinite(m.position.z))
    return std::nullopt;
  Pose p = Pose::Identity();
  p.linear() = *R;
  p.translation() = Eigen::Vector3d(m.position.x, m.position.y, m.position.z);
  return p;
}

inline std::optional<Pose> to_pose(const geometry_msgs::Transform& m) {
  const auto R = rotation_of(m.rotation.x, m.rotation.y, m.rotation.z, m.rotation.w);
  if (!R || !std::isfinite(m.translation.x) || !std::isfinite(m.translation.y) || !std::isfinite(m.translation.z))
    return std::nullopt;
  Pose p = Pose::Identity();
  p.linear() = *R;
  p.translation() = Eigen::Vector3d(m.translation.x, m.translation.y, m.translation.z);
  return p;
}

inline geometry_msgs::Pose to_pose_msg(const Pose& p) {
  geometry_msgs::Pose m;
  const Eigen::Quaterniond q(p.linear());
  m.position.x = p.translation().x(), m.position.y = p.translation().y(), m.position.z = p.translation().z();
  m.orientation.x = q.x(), m.orientation.y = q.y(), m.orientation.z = q.z(), m.orientation.w = q.w();
  return m;
}

inline geometry_msgs::Transform to_transform_msg(const Pose& p) {
  geometry_msgs::Transform m;
  const Eigen::Quaterniond q(p.linear());
  m.translation.x = p.translation().x(), m.translation.y = p.translation().y(), m.translation.z = p.translation().z();
  m.rotation.x = q.x(), m.rotation.y = q.y(), m.rotation.z = q.z(), m.rotation.w = q.w();
  return m;
}

/// The message's layout and bytes for io::decode_point_cloud2 (the bytes stay the message's).
inline io::PointCloud2View view_of(const sensor_msgs::PointCloud2& m) {
  io::PointCloud2View v;
  v.height = m.height, v.width = m.width, v.point_step = m.point_step, v.row_step = m.row_step;
  v.is_bigendian = m.is_bigendian != 0;
  for (const auto& f : m.fields) v.fields.push_back({f.name, f.offset, f.datatype, f.count});
  v.data = m.data.data();
  v.data_size = m.data.size();
  return v;
}

/// A PointCloud2 of one row of `width` points in an encoded layout (io/point_cloud2.hpp's, or the
/// segment and constraint clouds of segment_messages.hpp).
inline sensor_msgs::PointCloud2 to_cloud_msg(io::EncodedPointCloud2 e, std::uint32_t width, const std::string& frame_id) {
  sensor_msgs::PointCloud2 m;
  m.header.frame_id = frame_id;
  m.height = 1;
  m.width = width;
  for (const auto& f : e.fields) {
    sensor_msgs::PointField pf;
    pf.name = f.name, pf.offset = f.offset, pf.datatype = f.datatype, pf.count = f.count;
    m.fields.push_back(pf);
  }
  m.is_bigendian = false;
  m.point_step = e.point_step;
  m.row_step = e.point_step * m.width;
  m.data = std::move(e.data);
  m.is_dense = true;
  return m;
}

/// A PointCloud2 of segmap's layout (io::encode_point_cloud2: x y z intensity float32 [time]).
inline sensor_msgs::PointCloud2 to_cloud_msg(const PointCloud& points, const std::string& frame_id,
                                             const std::vector<float>& point_times = {}) {
  return to_cloud_msg(io::encode_point_cloud2(points, point_times), static_cast<std::uint32_t>(points.size()), frame_id);
}

}  // namespace segmap::ros_node
