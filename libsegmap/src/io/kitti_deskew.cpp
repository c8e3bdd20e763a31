// De-skewing of a KITTI sequence's scans with the motion of its poses (KittiSequence::revolution_motion,
// read_scan_deskewed). A file of its own so that the readers alone (kitti.cpp, which the fuzz targets
// compile) do not need the mapping code.

#include <algorithm>

#include "segmap/common/error.hpp"
#include "segmap/io/kitti.hpp"
#include "segmap/io/scan_deskew.hpp"

namespace segmap::io {

Pose KittiSequence::revolution_motion(std::size_t frame) const {
  if (!has_poses())
    throw InputError(poses_path_.string() + ": not found; the motion of scan " + frame_name(frame) +
                     " (to de-skew it) comes from the poses");
  const Pose T = pose_velo(frame);  // throws beyond the poses
  const std::size_t n = num_poses();
  auto usable = [&](std::size_t f) { return f < n && (times_.empty() || f < times_.size()); };
  const std::size_t a = frame > 0 && usable(frame - 1) ? frame - 1 : frame;
  const std::size_t b = usable(frame + 1) ? frame + 1 : frame;
  if (a == b) return Pose::Identity();
  const double ta = time(a), tb = time(b);
  if (!(tb > ta))
    throw InputError(times_path_.string() + ": frames " + std::to_string(a) + " and " +
                     std::to_string(b) + " have times " + std::to_string(ta) + " and " + std::to_string(tb) +
                     " s; times must increase to give the motion of scan " + frame_name(frame));
  const Pose Ta = a == frame ? T : pose_velo(a), Tb = b == frame ? T : pose_velo(b);
  return io::revolution_motion(Ta, Tb, tb - ta, (tb - ta) / static_cast<double>(b - a));
}

double KittiSequence::revolution_period(std::size_t frame) const {
  const std::size_t n = frames_.empty() ? 0 : frames_.back() + 1;
  auto usable = [&](std::size_t f) {
    return f < n && std::binary_search(frames_.begin(), frames_.end(), f) && (times_.empty() || f < times_.size());
  };
  const std::size_t a = frame > 0 && usable(frame - 1) ? frame - 1 : frame;
  const std::size_t b = usable(frame + 1) ? frame + 1 : frame;
  if (a == b) return 0.1;
  const double dt = (time(b) - time(a)) / static_cast<double>(b - a);
  if (!(dt > 0))
    throw InputError(times_path_.string() + ": frames " + std::to_string(a) + " and " + std::to_string(b) +
                     " have times " + std::to_string(time(a)) + " and " + std::to_string(time(b)) +
                     " s; times must increase to give the scan period of scan " + frame_name(frame));
  return dt;
}

Scan KittiSequence::read_scan_deskewed(std::size_t frame, bool with_labels) const {
  if (!needs_deskew_) return read_scan(frame, with_labels);
  return read_scan_deskewed(frame, revolution_motion(frame), with_labels);
}

Scan KittiSequence::read_scan_deskewed(std::size_t frame, const Pose& motion, bool with_labels) const {
  Scan scan = read_scan(frame, with_labels);
  if (!needs_deskew_) return scan;
  if (scan.point_times.empty()) {
    io::deskew_scan(scan.points, io::revolution_times_from_azimuth(scan.points), motion);
  } else {
    // The scan's own times, relative to the instant of its pose (the middle of the revolution).
    const double period = revolution_period(frame);
    std::vector<float> tau(scan.point_times.size());
    for (std::size_t i = 0; i < tau.size(); ++i)
      tau[i] = static_cast<float>(0.5 + static_cast<double>(scan.point_times[i]) / period);
    io::deskew_scan(scan.points, tau, motion);
  }
  return scan;
}

}  // namespace segmap::io
