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

#include "segmap/common/input_policy.hpp"
#include "segmap/io/kitti.hpp"
#include "segmap/io/scan_source.hpp"

namespace segmap::io {

/// What a ROS 1 bag must satisfy, checked by io::open_bag_source before any scan is decoded (policy::Invariant).
inline constexpr policy::Invariant kBagInvariants[] = {
    {"bag.readable", "the file exists and is a readable ROS 1 bag", policy::Treatment::Error, "no such file|not a readable ROS 1 bag|is not a regular file", "io::open_bag_source"},
    {"bag.topic", "the scan topic exists and holds sensor_msgs/PointCloud2; the odometry topic nav_msgs/Odometry", policy::Treatment::Error, "no topic|holds", "io::open_bag_source"},
    {"bag.messages", "every cloud message decodes (io::decode_point_cloud2) and its stamps strictly increase", policy::Treatment::Error, "PointCloud2|is not after|nanoseconds", "io::open_bag_source"},
    {"bag.poses", "every scan has a pose: inside the odometry's time span, or a tf path to the fixed frame", policy::Treatment::Error, "odometry|tf|transform", "io::open_bag_source"},
};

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

/// Indexes the bag (one pass over the topic's messages, reading each cloud's header and layout but
/// not its points, and, for poses, over the odometry / tf messages); scans are decoded on demand,
/// each read copying its one message out of the bag (the reader is thread-safe: reads share the
/// bag under a mutex and decode outside it).
///
/// Frames are the topic's messages in the bag's order, whose header stamps must strictly increase
/// (so they are also in stamp order); times are their header stamps minus the first (seconds, to
/// the nanosecond). A topic named without its leading '/' is found; frame ids are compared without
/// leading '/' (tf's old style).
///
/// Poses: with `odometry_topic`, the odometry (nav_msgs/Odometry, its messages' stamps strictly
/// increasing and all of one frame_id and child_frame_id) interpolated at each scan's stamp, linear in
/// the translation and slerp in the rotation; a scan at most half a scan period (the median stamp step)
/// beyond the first or last odometry message takes that message's pose, one further away is an error.
/// When the clouds' frame is not the odometry's child frame, the static transform between them from
/// /tf_static is appended. With `tf_fixed_frame`, every /tf and /tf_static transform of the bag in one
/// tf2::BufferCore, looked up at each scan's stamp (tf2 interpolates; it does not extrapolate). Neither:
/// no poses. Both: ConfigError.
///
/// Throws InputError naming the bag (and the message or scan) for: a missing file or one that is not
/// a readable bag (not a bag, truncated, unindexed), the topic absent (listing the topics the bag has)
/// or of another type (naming it), no messages on it, a cloud layout decode_point_cloud2 refuses (its
/// message, checked at open), stamps that do not increase (naming both), a scan outside the odometry's
/// time span or without a tf path to the fixed frame, an odometry child frame /tf_static does not link
/// to the clouds' frame, a pose or transform that is not rigid. ConfigError: no topic, an unknown
/// time_unit, both pose sources.
SourceDescription open_bag_source(const fs::path& bag, const BagSourceConfig& config);

struct BagWriteConfig {
  std::string topic = "/points";           ///< PointCloud2 topic of the scans
  std::string frame_id = "velodyne";       ///< the clouds' header.frame_id
  std::string odometry_topic = "/odom";    ///< nav_msgs/Odometry of the sensor poses (empty: none)
  std::string odometry_frame = "odom";     ///< the odometry's header.frame_id
  bool tf = true;                          ///< also the poses on /tf (odometry_frame -> frame_id)
  double start_time_s = 1.0e9;             ///< stamp of time 0 (ROS times must be positive)
};

/// Writes every frame of `seq` (its scans, labels not read, with per-point times when it has them, as
/// PointCloud2 in encode_point_cloud2's layout; its times as header stamps start_time_s + time(frame),
/// to the nanosecond; its velodyne poses when it has them, as nav_msgs/Odometry and on /tf) to a bag
/// of uncompressed chunks, atomically: `<bag>.tmp-<pid>`, renamed over `bag` when complete, removed on
/// any error. The bag's frame k (its k-th scan message) is seq.frames()[k]. Throws ConfigError on an
/// unusable config, InputError from reading `seq` (or times that do not increase to the nanosecond),
/// OutputError naming the bag when it cannot be written.
void write_bag(const fs::path& bag, const KittiSequence& seq, const BagWriteConfig& config = {});

}  // namespace segmap::io
