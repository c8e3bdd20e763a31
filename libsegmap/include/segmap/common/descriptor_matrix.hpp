#pragma once
// The one layout of segment descriptors everywhere (describers, the CNN, the segment map and its
// indexes, evaluation): one column per segment, dim x n, column-major, so that a segment's descriptor
// is a contiguous column and n descriptors are the bytes of a row-major n x dim array (a LibTorch
// tensor of shape [n, dim], a NumPy array of shape (n, dim), a .npy file of n rows).

#include <Eigen/Core>

namespace segmap {

/// Descriptors as columns: one column per segment (dim x n).
using DescriptorMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor>;

}  // namespace segmap
