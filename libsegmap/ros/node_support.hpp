#pragma once
// segmap_node's parts that need no ROS: the bounded scan queue between the subscriber callback and the
// worker, the buffer of stamped odometry poses that gives the pose at a cloud's stamp, the map as
// segmap-localize would save it now (the loop-closed map), and the scan preparation rules.

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "segmap/common/types.hpp"
#include "segmap/localization/segmap_system.hpp"
#include "segmap/recognition/segment_map.hpp"

namespace segmap::ros_node {

/// A FIFO of at most `capacity` items. push() never blocks: a full queue refuses the item (the caller
/// counts it as dropped). pop() waits for an item or close(); after close() the items left are still
/// popped, then pop() returns false.
template <class T>
class BoundedQueue {
 public:
  explicit BoundedQueue(std::size_t capacity) : capacity_(capacity < 1 ? 1 : capacity) {}

  /// False when full or closed (the item is not taken).
  bool push(T item) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (closed_ || items_.size() >= capacity_) return false;
      items_.push_back(std::move(item));
    }
    ready_.notify_one();
    return true;
  }
  bool pop(T& out) {
    std::unique_lock<std::mutex> lock(mutex_);
    ready_.wait(lock, [&] { return closed_ || !items_.empty(); });
    if (items_.empty()) return false;
    out = std::move(items_.front());
    items_.pop_front();
    return true;
  }
  void close() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      closed_ = true;
    }
    ready_.notify_all();
  }
  std::size_t size() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return items_.size();
  }
  std::size_t capacity() const { return capacity_; }

 private:
  const std::size_t capacity_;
  mutable std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<T> items_;
  bool closed_ = false;
};

/// Poses stamped in integer nanoseconds (ROS stamps), in arrival order; stamps must increase (an older or
/// equal stamp is refused). pose_at(t): the pose of a stamp equal to t exactly (bit for bit as given), else
/// interpolated between the two poses around t (translation linearly, rotation by slerp); nullopt when t is
/// before the oldest pose kept or after the newest. Keeps at most `capacity` poses (the oldest leave).
/// Thread-safe; wait_for() blocks until a pose at or after t has arrived, the timeout passes, or cancel().
class StampedPoseBuffer {
 public:
  explicit StampedPoseBuffer(std::size_t capacity = 100000) : capacity_(capacity < 2 ? 2 : capacity) {}

  bool push(std::int64_t stamp_ns, const Pose& pose);
  std::optional<Pose> pose_at(std::int64_t stamp_ns) const;
  /// pose_at(t) once the newest stamp is at or after t (or at the timeout: nullopt when still not covered).
  std::optional<Pose> wait_for(std::int64_t stamp_ns, std::chrono::milliseconds timeout);
  void cancel();
  std::size_t size() const;
  /// Newest stamp, or nullopt when empty.
  std::optional<std::int64_t> newest() const;

 private:
  std::optional<Pose> lookup(std::int64_t stamp_ns) const;  // with mutex_ held

  const std::size_t capacity_;
  mutable std::mutex mutex_;
  std::condition_variable arrived_;
  std::deque<std::pair<std::int64_t, Pose>> poses_;
  bool cancelled_ = false;
};

/// Interpolates between two poses: a at s = 0, b at s = 1 (translation linear, rotation slerp).
Pose interpolate_pose(const Pose& a, const Pose& b, double s);

/// The correction C_k = P_k * O_k^-1 that takes what scan k saw at its odometry pose O_k to its corrected pose
/// P_k, for every scan of the system (C_k is the map -> odom transform after scan k).
PoseList corrections(const localization::SegMapSystem& system);

/// Whether the system's map is held in the odometry frame right now (online, correct_map false, before
/// finish()): its segments then need corrections() to be in the map frame. `finished`: finish() was called.
bool map_in_odometry_frame(const localization::SegMapSystem& system, bool finished);

/// The correction of the map entry at `slot` (identity when the map is already corrected or the entry
/// belongs to no scan of the drive).
Pose entry_correction(const localization::SegMapSystem& system, const PoseList& corr, bool in_odometry_frame,
                      std::uint32_t slot);

/// The map as segmap-localize --save-map writes it at the end of an online run: every live segment moved by the
/// correction of the scan it was described in (when the map is still in the odometry frame), with its
/// descriptor, quantiser or index as stored (ApproximateIndex::subset). Call with the system not processing.
recognition::SegmentMap corrected_map_copy(const localization::SegMapSystem& system, bool finished);

/// The map in the map frame for display: every live segment moved by its correction, with its points (kept
/// with export_map) and, when asked, its descriptor. Copied with the system not processing; used after.
struct MapSnapshot {
  std::vector<std::uint64_t> ids;
  std::vector<Eigen::Vector3d> centroids;
  std::vector<int> classes;
  std::vector<std::vector<Eigen::Vector3f>> points;  ///< per segment (empty without kept points)
  DescriptorMatrix descriptors;         ///< one column per segment (with_descriptors)
  std::size_t total_points() const;
};
MapSnapshot corrected_map_snapshot(const localization::SegMapSystem& system, bool finished, bool with_points,
                                   bool with_descriptors);

/// Drops the non-finite returns of a decoded cloud (and their per-point times); returns how many.
std::size_t drop_nonfinite(PointCloud& points, std::vector<float>& point_times);

/// Per-point times [s] as revolution fractions (io/scan_deskew.hpp): the first return 0, the last 1, as
/// KittiSequence does for sources with per-point times; all 0.5 when they span no time.
std::vector<float> revolution_fractions(const std::vector<float>& point_times);

}  // namespace segmap::ros_node
