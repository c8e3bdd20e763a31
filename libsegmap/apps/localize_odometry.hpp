#pragma once
// segmap-localize's odometry: where the pose of each scan of an online drive comes from. Either a
// poses file (`--odometry FILE`, or <kitti>/odometry/<seq>.txt), read per frame, or the LiDAR odometry
// front end (`--odometry lidar`, the default without a file), which registers the scan as it is read
// and hands on the de-skewed scan.

#include <memory>
#include <string>

#include "segmap/io/kitti.hpp"
#include "segmap/odometry/lidar_odometry.hpp"

namespace segmap::app {

class DriveOdometry {
 public:
  /// Poses of `drive` (a sequence opened with the odometry file), each multiplied by `rebase` from the left;
  /// when `drive.needs_deskew()`, next() de-skews each scan with the odometry's motion over its revolution.
  explicit DriveOdometry(const io::KittiSequence& drive, const Pose& rebase = Pose::Identity());
  /// The LiDAR front end, its first pose `start`; it de-skews only when `config.deskew` and `deskew` (the
  /// reader's rule for the sequence, KittiSequence::needs_deskew).
  DriveOdometry(odometry::LidarOdometryConfig config, bool deskew, const Pose& start);

  bool lidar() const { return static_cast<bool>(lidar_); }
  /// The odometry pose of frame `frame` taken at `time_s`. With the front end, registers `points` and
  /// replaces them by the scan as registered (de-skewed where needed); with a file, de-skews them where
  /// needed. The same points in the same order either way, so per-point labels still match; `ms` gets the
  /// time spent.
  Pose next(std::size_t frame, double time_s, PointCloud& points, double& ms);
  /// "odometry_source: ...\n" and, with the front end, its failure counts (OdometryStats::yaml).
  std::string yaml() const;

 private:
  const io::KittiSequence* drive_ = nullptr;
  bool deskew_file_ = false;
  Pose rebase_ = Pose::Identity();
  std::unique_ptr<odometry::LidarOdometry> lidar_;
};

/// What segmap-localize was told to use: a poses file (`file`, the sequence opened with it) or the front end.
struct OdometryChoice {
  const io::KittiSequence* file = nullptr;  ///< null: the LiDAR odometry
  odometry::LidarOdometryConfig lidar;
  bool deskew = false;  ///< the scans need de-skewing (KittiSequence::needs_deskew)
  /// The odometry of one drive: the file's poses multiplied by `file_rebase`, or the front end started at
  /// `lidar_start`.
  DriveOdometry make(const Pose& file_rebase, const Pose& lidar_start) const {
    return file ? DriveOdometry(*file, file_rebase) : DriveOdometry(lidar, deskew, lidar_start);
  }
};

}  // namespace segmap::app
