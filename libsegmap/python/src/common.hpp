#pragma once
// What every binding file of the `segmap` Python module shares: NumPy arrays checked at the edge
// (shape and dtype, naming the argument), arrays that view C++ buffers without a copy, poses as
// (4, 4) arrays, and the generic binding of a config struct through its `visit` list.
// docs/python.md describes the module for its users.

#include <cstdint>
#include <memory>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "segmap/common/types.hpp"

namespace segmap::python {

namespace py = pybind11;

/// "(5, 3) float64" for messages.
std::string describe_array(const py::array& a);

/// `obj` as a C-contiguous array of dtype T with `ndim` dimensions, each the given size or -1 (any);
/// throws ValueError naming `arg` and the expected shape otherwise. Converts nothing but the memory
/// layout (a strided view is copied into a contiguous one): a wrong dtype is an error.
template <class T>
py::array_t<T, py::array::c_style> checked_array(const py::handle& obj, const char* arg,
                                                 const std::vector<py::ssize_t>& shape, const char* expected) {
  auto fail = [&](const std::string& got) {
    throw py::value_error(std::string(arg) + ": expected " + expected + ", got " + got);
  };
  if (!py::isinstance<py::array>(obj)) fail(std::string("a ") + std::string(py::str(py::type::of(obj).attr("__name__"))));
  const py::array a = py::reinterpret_borrow<py::array>(obj);
  if (!py::isinstance<py::array_t<T>>(a) || a.ndim() != static_cast<py::ssize_t>(shape.size())) fail(describe_array(a));
  for (std::size_t i = 0; i < shape.size(); ++i)
    if (shape[i] >= 0 && a.shape(static_cast<py::ssize_t>(i)) != shape[i]) fail(describe_array(a));
  return py::array_t<T, py::array::c_style>::ensure(a);
}

/// A NumPy array that owns `values` (moved into a capsule, no copy) with the given shape.
template <class T>
py::array_t<T> owning_array(std::vector<T>&& values, std::vector<py::ssize_t> shape) {
  auto* holder = new std::vector<T>(std::move(values));
  py::capsule owner(holder, [](void* p) { delete static_cast<std::vector<T>*>(p); });
  return py::array_t<T>(std::move(shape), holder->data(), owner);
}

/// A read-only array of `data` that keeps `owner` (the Python object holding the buffer) alive: no copy.
template <class T>
py::array_t<T> view(const T* data, std::vector<py::ssize_t> shape, const py::handle& owner) {
  py::array_t<T> a(std::move(shape), data, owner);
  py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return a;
}

/// (N, 3) float32 view of points held by `owner`.
inline py::array_t<float> view_points3(const std::vector<Eigen::Vector3f>& points, const py::handle& owner) {
  static_assert(sizeof(Eigen::Vector3f) == 3 * sizeof(float), "Vector3f is three packed floats");
  return view(reinterpret_cast<const float*>(points.data()), {static_cast<py::ssize_t>(points.size()), 3}, owner);
}

/// Points (N, 4) float32 (x, y, z, intensity) <-> PointCloud; (N, 3) is accepted with intensity 0.
PointCloud to_point_cloud(const py::handle& obj, const char* arg);
py::array_t<float> from_point_cloud(PointCloud&& cloud);
/// (N, 3) float32 <-> points.
std::vector<Eigen::Vector3f> to_points3(const py::handle& obj, const char* arg);
py::array_t<float> from_points3(const std::vector<Eigen::Vector3f>& points);
/// uint32 SemanticKITTI labels (semantic in the low 16 bits) of N points, or None / empty.
std::vector<PointLabel> to_labels(const py::handle& obj, const char* arg, std::size_t n_points);
py::array_t<std::uint32_t> from_labels(const std::vector<PointLabel>& labels);
/// (4, 4) float64 rigid transform <-> Pose; a matrix that is not rigid is a ValueError.
Pose to_pose(const py::handle& obj, const char* arg);
py::array_t<double> from_pose(const Pose& pose);
/// (N, 4, 4) float64.
py::array_t<double> from_poses(const PoseList& poses);
PoseList to_poses(const py::handle& obj, const char* arg);
Eigen::Vector3d to_vector3(const py::handle& obj, const char* arg);
py::array_t<double> from_vector3(const Eigen::Vector3d& v);

/// Config structs from a dict (nested like the YAML files), with the YAML loader's errors.
void bind_configs(py::module_& m);
void bind_io(py::module_& m);
void bind_segmentation(py::module_& m);
void bind_description(py::module_& m);
void bind_recognition(py::module_& m);
void bind_localization(py::module_& m);
void bind_odometry(py::module_& m);
void bind_evaluation(py::module_& m);

}  // namespace segmap::python
