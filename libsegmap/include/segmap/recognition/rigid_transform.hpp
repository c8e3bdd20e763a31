#pragma once
// Least-squares rigid transform between matched 3-D points (Umeyama 1991, no scale).

#include <vector>

#include <Eigen/Core>

#include "segmap/common/types.hpp"

namespace segmap::recognition {

using Point3List = std::vector<Eigen::Vector3d, Eigen::aligned_allocator<Eigen::Vector3d>>;

/// T minimising sum ||dst_i - T src_i||^2 (rotation and translation only).
/// Throws InputError with fewer than 3 pairs or sizes that differ.
Pose estimate_rigid_transform(const Point3List& src, const Point3List& dst);

/// Root mean square of ||dst_i - T src_i||.
double rms_residual(const Pose& T, const Point3List& src, const Point3List& dst);

}  // namespace segmap::recognition
