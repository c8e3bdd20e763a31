#pragma once
// kd-tree (nanoflann) over 3-D points that can grow and shrink: segment centroids of a map.
// Points are held in float (12 bytes; sub-millimetre within 10 km of the origin).
// nanoflann stays out of this header.

#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>

namespace segmap::recognition {

class CentroidIndex {
 public:
  CentroidIndex();
  ~CentroidIndex();
  CentroidIndex(CentroidIndex&&) noexcept;
  CentroidIndex& operator=(CentroidIndex&&) noexcept;

  /// Adds a point; returns its id (ids are never reused).
  std::uint32_t add(const Eigen::Vector3d& p);
  /// Removes point `id` from future queries.
  void remove(std::uint32_t id);
  std::size_t size() const { return live_; }
  /// Point `id` as stored (float precision), also after remove().
  Eigen::Vector3d point(std::uint32_t id) const { return points_[id].cast<double>(); }
  /// Ids handed out so far (live and removed).
  std::size_t ids() const { return points_.size(); }
  /// Bytes of the points and flags (nanoflann's trees not counted).
  std::size_t memory_bytes() const { return points_.capacity() * sizeof(Eigen::Vector3f) + alive_.capacity(); }

  /// Ids of the live points within `radius` of `q` (any order).
  std::vector<std::uint32_t> radius(const Eigen::Vector3d& q, double radius) const;
  /// Id of the nearest live point and its distance; false when the index is empty.
  bool nearest(const Eigen::Vector3d& q, std::uint32_t& id, double& distance) const;

  struct Impl;  // public so that the nanoflann adaptor can name it

 private:
  std::vector<Eigen::Vector3f> points_;
  std::vector<std::uint8_t> alive_;
  std::size_t live_ = 0;
  std::unique_ptr<Impl> impl_;
};

}  // namespace segmap::recognition
