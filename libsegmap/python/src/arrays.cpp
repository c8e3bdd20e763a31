// NumPy arrays <-> the library's point, label and pose types (common.hpp).

#include <cmath>
#include <cstring>

#include "common.hpp"
#include "segmap/common/pose_math.hpp"

namespace segmap::python {

std::string describe_array(const py::array& a) {
  std::ostringstream os;
  os << "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) os << (i ? ", " : "") << a.shape(i);
  if (a.ndim() == 1) os << ",";
  os << ") " << std::string(py::str(a.dtype()));
  return "an array of shape " + os.str();
}

PointCloud to_point_cloud(const py::handle& obj, const char* arg) {
  if (py::isinstance<py::array>(obj) && py::reinterpret_borrow<py::array>(obj).ndim() == 2 &&
      py::reinterpret_borrow<py::array>(obj).shape(1) == 3) {
    const auto a = checked_array<float>(obj, arg, {-1, 3}, "an (N, 4) or (N, 3) float32 array");
    PointCloud out(static_cast<std::size_t>(a.shape(0)));
    const float* p = a.data();
    for (std::size_t i = 0; i < out.size(); ++i) out[i] = {p[3 * i], p[3 * i + 1], p[3 * i + 2], 0.f};
    return out;
  }
  const auto a = checked_array<float>(obj, arg, {-1, 4}, "an (N, 4) or (N, 3) float32 array");
  PointCloud out(static_cast<std::size_t>(a.shape(0)));
  if (!out.empty()) std::memcpy(static_cast<void*>(out.data()), a.data(), out.size() * sizeof(PointXYZI));
  return out;
}

py::array_t<float> from_point_cloud(PointCloud&& cloud) {
  const auto n = static_cast<py::ssize_t>(cloud.size());
  auto* holder = new PointCloud(std::move(cloud));
  py::capsule owner(holder, [](void* p) { delete static_cast<PointCloud*>(p); });
  return py::array_t<float>({n, py::ssize_t{4}}, reinterpret_cast<float*>(holder->data()), owner);
}

std::vector<Eigen::Vector3f> to_points3(const py::handle& obj, const char* arg) {
  const auto a = checked_array<float>(obj, arg, {-1, 3}, "an (N, 3) float32 array");
  std::vector<Eigen::Vector3f> out(static_cast<std::size_t>(a.shape(0)));
  const float* p = a.data();
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = {p[3 * i], p[3 * i + 1], p[3 * i + 2]};
  return out;
}

py::array_t<float> from_points3(const std::vector<Eigen::Vector3f>& points) {
  py::array_t<float> out({static_cast<py::ssize_t>(points.size()), py::ssize_t{3}});
  float* p = out.mutable_data();
  for (std::size_t i = 0; i < points.size(); ++i)
    for (int k = 0; k < 3; ++k) p[3 * i + static_cast<std::size_t>(k)] = points[i][k];
  return out;
}

std::vector<PointLabel> to_labels(const py::handle& obj, const char* arg, std::size_t n_points) {
  if (obj.is_none()) return {};
  const auto a = checked_array<std::uint32_t>(obj, arg, {-1}, "a (N,) uint32 array or None");
  const auto n = static_cast<std::size_t>(a.shape(0));
  if (n == 0) return {};
  if (n != n_points)
    throw py::value_error(std::string(arg) + ": " + std::to_string(n) + " labels for " + std::to_string(n_points) +
                          " points (one per point, or None)");
  std::vector<PointLabel> out(n);
  for (std::size_t i = 0; i < n; ++i) out[i] = PointLabel::decode(a.data()[i]);
  return out;
}

py::array_t<std::uint32_t> from_labels(const std::vector<PointLabel>& labels) {
  py::array_t<std::uint32_t> out(static_cast<py::ssize_t>(labels.size()));
  for (std::size_t i = 0; i < labels.size(); ++i) out.mutable_data()[i] = labels[i].encode();
  return out;
}

Pose to_pose(const py::handle& obj, const char* arg) {
  const auto a = checked_array<double>(obj, arg, {4, 4}, "a (4, 4) float64 rigid transform");
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = a.at(r, c);
  const std::string problem = rigid_transform_problem(m.topRows<3>());
  if (!problem.empty()) throw py::value_error(std::string(arg) + ": not a rigid transform: " + problem);
  if (m(3, 0) != 0 || m(3, 1) != 0 || m(3, 2) != 0 || m(3, 3) != 1)
    throw py::value_error(std::string(arg) + ": the last row of a rigid transform is [0, 0, 0, 1]");
  Pose p = Pose::Identity();
  p.matrix() = m;
  return p;
}

py::array_t<double> from_pose(const Pose& pose) {
  py::array_t<double> out({py::ssize_t{4}, py::ssize_t{4}});
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) out.mutable_at(r, c) = pose.matrix()(r, c);
  return out;
}

py::array_t<double> from_poses(const PoseList& poses) {
  py::array_t<double> out({static_cast<py::ssize_t>(poses.size()), py::ssize_t{4}, py::ssize_t{4}});
  for (std::size_t i = 0; i < poses.size(); ++i)
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) out.mutable_at(static_cast<py::ssize_t>(i), r, c) = poses[i].matrix()(r, c);
  return out;
}

PoseList to_poses(const py::handle& obj, const char* arg) {
  const auto a = checked_array<double>(obj, arg, {-1, 4, 4}, "an (N, 4, 4) float64 array of rigid transforms");
  PoseList out;
  for (py::ssize_t i = 0; i < a.shape(0); ++i) {
    const std::string name = std::string(arg) + "[" + std::to_string(i) + "]";
    out.push_back(to_pose(a[py::int_(i)], name.c_str()));
  }
  return out;
}

Eigen::Vector3d to_vector3(const py::handle& obj, const char* arg) {
  const auto a = checked_array<double>(obj, arg, {3}, "a (3,) float64 array");
  return {a.at(0), a.at(1), a.at(2)};
}

py::array_t<double> from_vector3(const Eigen::Vector3d& v) {
  py::array_t<double> out(3);
  for (int k = 0; k < 3; ++k) out.mutable_at(k) = v[k];
  return out;
}

}  // namespace segmap::python
