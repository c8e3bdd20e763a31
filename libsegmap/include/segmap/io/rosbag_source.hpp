#pragma once
// ROS 1 bags as scan sources, and KITTI-layout sequences written as bags.
//
// Defined in the segmap_rosbag library (target segmap::rosbag, built when ROS 1 is installed:
// cmake SEGMAP_HAVE_ROS), not in libsegmap: only the programs that read or write bags load
// rosbag. No ROS header is included here.
//
// A scan is one sensor_msgs/PointCloud2 message on `topic` (decoded by io/point_cloud2.hpp); its
// time is the message's header.stamp. Poses, when asked for, come from nav_msgs/Odometry messages
// on `odometry_topic` or from the bag's /tf and /tf_static (the cloud's frame in `tf_fixed_frame`),
// interpolated at each scan's stamp.

#include <filesystem>
#include <string>

#include "segmap/io/kitti.hpp"
#include "segmap/io/scan_source.hpp"

namespace segmap::io {

struct BagSourceConfig {
  /// The sensor_msgs/PointCloud2 topic of the scans (required).
  std::string topic;
  /// A nav_msgs/Odometry topic whose poses are the sensor's (child_frame_id the cloud's frame, or
  /// a frame /tf_static links to it). Empty: no odometry topic.
  std::string odometry_topic;
  /// With no odometry topic: the fixed frame in which /tf gives the cloud's frame. Empty: no poses.
  std::string tf_fixed_frame;
  /// Unit of the per-point time field (PointCloud2Options::time_unit).
  std::string time_unit = "auto";
};

/// Indexes the bag (one pass over the topic's message headers and, for poses, the odometry / tf
/// messages); scans are decoded on demand. Frames are the topic's messages in stamp order; times
/// are their header stamps minus the first (seconds). Throws InputError naming the bag: not a
/// readable bag (missing, truncated, not a bag), no messages on the topic (listing the topics the
/// bag has), the topic not PointCloud2, stamps that do not increase, a scan outside the odometry's
/// time span or without a tf path to the fixed frame, an odometry child frame not linked to the
/// cloud's frame.
SourceDescription open_bag_source(const fs::path& bag, const BagSourceConfig& config);

struct BagWriteConfig {
  std::string topic = "/points";           ///< PointCloud2 topic of the scans
  std::string frame_id = "velodyne";       ///< the clouds' header.frame_id
  std::string odometry_topic = "/odom";    ///< nav_msgs/Odometry of the sensor poses (empty: none)
  std::string odometry_frame = "odom";     ///< the odometry's header.frame_id
  bool tf = true;                          ///< also the poses on /tf (odometry_frame -> frame_id)
  double start_time_s = 1.0e9;             ///< stamp of time 0 (ROS times must be positive)
};

/// Writes every frame of `seq` (its scans with per-point times when it has them, its times, its
/// velodyne poses when it has them) to a bag, atomically (a temporary file renamed over `bag`).
void write_bag(const fs::path& bag, const KittiSequence& seq, const BagWriteConfig& config = {});

}  // namespace segmap::io
