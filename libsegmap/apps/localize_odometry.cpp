#include "localize_odometry.hpp"

#include "segmap/common/timing.hpp"
#include "segmap/io/scan_deskew.hpp"

namespace segmap::app {

DriveOdometry::DriveOdometry(const io::KittiSequence& drive, const Pose& rebase)
    : drive_(&drive), deskew_file_(drive.needs_deskew()), rebase_(rebase) {}

DriveOdometry::DriveOdometry(odometry::LidarOdometryConfig config, bool deskew, const Pose& start) {
  config.deskew = config.deskew && deskew;
  lidar_ = std::make_unique<odometry::LidarOdometry>(config, start);
}

Pose DriveOdometry::next(std::size_t frame, double time_s, PointCloud& points, double& ms) {
  ms = 0;
  const auto t0 = Clock::now();
  if (!lidar_) {
    if (deskew_file_) {
      io::deskew_scan(points, io::revolution_times_from_azimuth(points), drive_->revolution_motion(frame));
      ms = ms_since(t0);
    }
    return rebase_ * drive_->pose_velo(frame);
  }
  PointCloud registered;
  const odometry::OdometryResult r = lidar_->process(points, time_s, nullptr, &registered);
  points.swap(registered);
  ms = ms_since(t0);
  return r.pose;
}

std::string DriveOdometry::yaml() const {
  if (!lidar_)
    return "odometry_source: " + drive_->poses_path().string() + "\nodometry_deskew: " +
           (deskew_file_ ? "true" : "false") + "\n";
  return std::string("odometry_source: lidar\nodometry_deskew: ") + (lidar_->config().deskew ? "true" : "false") +
         "\n" + lidar_->stats().yaml();
}

}  // namespace segmap::app
