#pragma once
// Exact k-nearest-neighbour retrieval of descriptors by brute force.
//
// Squared L2 distances ||q||^2 + ||m||^2 - 2 q.m are computed for a batch of queries
// with one GEMM against the whole map. At 64 dimensions this beats a kd-tree for maps
// up to ~100k entries (docs/benchmarks.md, ../shared/notes/toolchain.md) and it is exact.

#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace segmap::recognition {

/// One retrieved map entry.
struct Neighbor {
  std::uint32_t index = 0;  ///< column of the map
  float distance = 0.f;     ///< L2 distance in descriptor space
};

/// Descriptors as columns: one column per entry (dim x n).
using DescriptorMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor>;

class DescriptorIndex {
 public:
  /// An empty index of descriptors of `dim` values.
  explicit DescriptorIndex(int dim = 0);
  /// An index over the columns of `descriptors`.
  explicit DescriptorIndex(const DescriptorMatrix& descriptors);

  int dim() const { return dim_; }
  std::size_t size() const { return size_; }

  /// Appends one entry (amortised O(dim)); returns its index. Throws InputError on a wrong size.
  std::uint32_t add(const Eigen::Ref<const Eigen::VectorXf>& descriptor);
  /// Overwrites entry `index`.
  void set(std::uint32_t index, const Eigen::Ref<const Eigen::VectorXf>& descriptor);
  /// Entry `index` (a view valid until the next add()).
  Eigen::Map<const Eigen::VectorXf> descriptor(std::uint32_t index) const;

  /// The k nearest entries of every query column, ascending by distance (ties by index).
  /// `allowed`, when non-empty, has one flag per entry; entries flagged 0 are never returned.
  /// Fewer than k are returned when fewer entries are allowed. `batch` queries share a GEMM.
  std::vector<std::vector<Neighbor>> knn(const DescriptorMatrix& queries, std::size_t k,
                                         const std::vector<std::uint8_t>& allowed = {},
                                         std::size_t batch = 256) const;

 private:
  int dim_ = 0;
  std::size_t size_ = 0;
  DescriptorMatrix data_;       // dim x capacity; the first size_ columns are used
  Eigen::VectorXf sq_norms_;    // capacity
};

}  // namespace segmap::recognition
