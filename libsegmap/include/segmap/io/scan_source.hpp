#pragma once
// Sequences whose scans are not in a KITTI velodyne/ folder: a folder of scan files
// (io/scan_folder.hpp), a ROS 1 bag (io/rosbag_source.hpp, library segmap_rosbag). Each such
// source describes itself once (frames, times, sensor poses, where messages should point) and
// reads a frame's returns on demand; io::KittiSequence::from_source turns that into the one
// sequence type every program reads, so that segmentation, extraction, odometry and
// localization treat every source alike.
//
// The frame of a source is the sensor's: its calibration is the identity (KITTI's Tr), so its
// poses are the sensor's poses in the world frame, and poses files written from it are too.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "segmap/common/types.hpp"

namespace segmap::io {

namespace fs = std::filesystem;

/// The returns of one frame as a source stores them, before anything is dropped.
struct RawScan {
  PointCloud points;
  /// Per-point time in seconds relative to the scan's time (its stamp, the instant of its pose) when
  /// the source has them (PointCloud2's time field); else empty. A point at time t was measured from
  /// the sensor pose of instant scan time + t (de-skewing, KittiSequence::read_scan_deskewed).
  std::vector<float> point_times;
  /// The scan had no intensity (it reads as 0 in `points`).
  bool no_intensity = false;
};

/// Reads a frame's returns. Implementations are safe to call from several threads at once.
class ScanReader {
 public:
  virtual ~ScanReader() = default;
  /// The raw returns of `frame` (an index into SourceDescription::frames). Throws InputError
  /// naming name(frame) on an unreadable or corrupt scan.
  virtual RawScan read(std::size_t frame) const = 0;
  /// How messages name the frame: its file, or "drive.bag:/points message 12".
  virtual std::string name(std::size_t frame) const = 0;
};

/// What a source knows about its sequence, checked once when it is opened.
struct SourceDescription {
  std::string sequence;            ///< a name for summaries: the folder's or the bag's stem
  fs::path location;               ///< the folder or the bag: messages and sequence_dir() name it
  std::size_t frames = 0;          ///< frames 0 .. frames-1
  PoseList poses;                  ///< sensor pose in the world per frame, or empty
  fs::path poses_origin;           ///< named in messages about the poses (a file, or "bag:/odom")
  std::vector<double> times;       ///< seconds per frame, strictly increasing, or empty (10 Hz assumed)
  fs::path times_origin;           ///< named in messages about the times
  bool has_point_times = false;    ///< the scans carry per-point times (used to de-skew, see KittiSequence)
  std::vector<std::size_t> empty_frames;  ///< frames known to be empty at open (counted as 0-byte scans)
  std::shared_ptr<const ScanReader> reader;
};

}  // namespace segmap::io
