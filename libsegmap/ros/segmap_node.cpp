// segmap_node: SegMap's online system (localization::SegMapSystem: segmentation, description, loop closure
// with the pose graph) live on ROS 1 clouds (docs/ros.md).
//
// Threads: roscpp's spinner thread runs the cloud and odometry callbacks, which only queue (a bounded queue
// of message pointers: a full queue drops the cloud, counted and warned; the callback never blocks); one
// worker thread takes the clouds in order, waits (at most ~pose_timeout) for the pose at the cloud's stamp
// (odometry topic, tf, or the LiDAR odometry, which runs on the worker too), decodes the cloud, runs
// SegMapSystem::process under the system's mutex and publishes the path, map -> odom, and the closures; a
// second spinner thread with its own callback queue runs ~save_map and the map timer, which copy what they
// need under the same mutex and do the slow part (writing, encoding) outside it. The main thread waits for
// SIGINT / SIGTERM or roscpp's shutdown, then closes the queue, lets the worker finish the clouds already
// queued, calls finish(), publishes the final state, writes the CSV files and exits 0.

#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <unistd.h>
#include <vector>

#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <nav_msgs/Odometry.h>
#include <nav_msgs/Path.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_srvs/Trigger.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_broadcaster.h>
#include <tf2_ros/transform_listener.h>
#include <visualization_msgs/MarkerArray.h>

#include "segmap/app/yaml_config.hpp"
#include "segmap/common/error.hpp"
#include "segmap/description/cnn_descriptor.hpp"
#include "segmap/description/segment_describer.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/io/point_cloud2.hpp"
#include "segmap/localization/map_file.hpp"
#include "segmap/localization/segmap_system.hpp"
#include "segmap/io/scan_deskew.hpp"
#include <unordered_map>
#include <unordered_set>
#include "segmap/odometry/lidar_odometry.hpp"
#include "node_config.hpp"
#include "node_signals.hpp"
#include "node_support.hpp"
#include "ros_convert.hpp"
#include "segment_messages.hpp"

namespace fs = std::filesystem;
using namespace segmap;
using namespace segmap::ros_node;

namespace {


/// A bad parameter or setup: one ROS_FATAL line; main() exits non-zero.
struct FatalError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

std::string one_line(const std::string& s) { return app::printable(s, 2000); }

std::string stamp_text(const ros::Time& t) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%u.%09u", t.sec, t.nsec);
  return buf;
}

std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

std::string pose_csv(const Pose& p) {
  const Eigen::Quaterniond q(p.linear());
  return num(p.translation().x()) + "," + num(p.translation().y()) + "," + num(p.translation().z()) + "," +
         num(q.x()) + "," + num(q.y()) + "," + num(q.z()) + "," + num(q.w());
}

struct Params {
  std::string config, model, cloud_topic = "/points", odometry = "topic", odometry_topic = "/odom";
  std::string map_frame = "map", odom_frame = "odom", map_file = "segmap.map";
  std::string final_path_csv, final_closures_csv, deskew = "auto", time_unit = "auto";
  std::vector<std::string> overrides;
  bool map_points = false, save_map_on_exit = false, publish_odom_tf = true, publish_segments = false;
  int robot_id = 0;
  int queue_size = 10, map_cloud_max_points = 2000000;
  double pose_timeout_s = 0.5, map_publish_period_s = 2.0, reconstruction_period_s = 10.0;
};

Params read_params(ros::NodeHandle& pnh) {
  Params p;
  if (!pnh.getParam("config", p.config) || p.config.empty())
    throw FatalError("~config is required: a YAML file in the format of segmap-localize --config "
                     "(e.g. configs/localize/sim.yaml)");
  pnh.getParam("model", p.model);
  pnh.param<std::string>("cloud_topic", p.cloud_topic, p.cloud_topic);
  pnh.param<std::string>("odometry", p.odometry, p.odometry);
  pnh.param<std::string>("odometry_topic", p.odometry_topic, p.odometry_topic);
  pnh.param<std::string>("map_frame", p.map_frame, p.map_frame);
  pnh.param<std::string>("odom_frame", p.odom_frame, p.odom_frame);
  pnh.param<std::string>("map_file", p.map_file, p.map_file);
  pnh.param<std::string>("final_path_csv", p.final_path_csv, "");
  pnh.param<std::string>("final_closures_csv", p.final_closures_csv, "");
  pnh.param<std::string>("deskew", p.deskew, p.deskew);
  pnh.param<std::string>("time_unit", p.time_unit, p.time_unit);
  pnh.param("map_points", p.map_points, p.map_points);
  pnh.param("save_map_on_exit", p.save_map_on_exit, p.save_map_on_exit);
  pnh.param("publish_odom_tf", p.publish_odom_tf, p.publish_odom_tf);
  pnh.param("publish_segments", p.publish_segments, p.publish_segments);
  pnh.param("robot_id", p.robot_id, p.robot_id);
  pnh.param("queue_size", p.queue_size, p.queue_size);
  pnh.param("pose_timeout", p.pose_timeout_s, p.pose_timeout_s);
  pnh.param("map_publish_period", p.map_publish_period_s, p.map_publish_period_s);
  pnh.param("reconstruction_period", p.reconstruction_period_s, p.reconstruction_period_s);
  pnh.param("map_cloud_max_points", p.map_cloud_max_points, p.map_cloud_max_points);
  // ~set: "key=value" overrides after the file, as segmap-localize's --set (a list, or one string of them
  // separated by spaces).
  if (pnh.hasParam("set")) {
    std::vector<std::string> list;
    std::string one;
    if (pnh.getParam("set", list)) {
      p.overrides = list;
    } else if (pnh.getParam("set", one)) {
      std::istringstream in(one);
      for (std::string s; in >> s;) p.overrides.push_back(s);
    } else {
      throw FatalError("~set must be a list of key=value strings or one string of them separated by spaces");
    }
  }
  if (p.odometry != "topic" && p.odometry != "tf" && p.odometry != "lidar")
    throw FatalError("~odometry '" + one_line(p.odometry) + "' is unknown: topic (nav_msgs/Odometry on "
                     "~odometry_topic), tf (~odom_frame -> the cloud's frame on /tf) or lidar (the built-in LiDAR odometry)");
  if (p.deskew != "auto" && p.deskew != "true" && p.deskew != "false")
    throw FatalError("~deskew '" + one_line(p.deskew) + "' is unknown: auto (when the clouds carry per-point times), "
                     "true or false");
  if (p.queue_size < 1 || p.queue_size > 10000) throw FatalError("~queue_size must be in [1, 10000]");
  if (!(p.pose_timeout_s >= 0 && p.pose_timeout_s <= 60)) throw FatalError("~pose_timeout must be in [0, 60] s");
  if (!(p.map_publish_period_s > 0 && p.map_publish_period_s <= 3600))
    throw FatalError("~map_publish_period must be in (0, 3600] s");
  if (!(p.reconstruction_period_s > 0 && p.reconstruction_period_s <= 36000))
    throw FatalError("~reconstruction_period must be in (0, 36000] s");
  if (p.map_cloud_max_points < 1) throw FatalError("~map_cloud_max_points must be at least 1");
  if (p.robot_id < 0 || p.robot_id > 65535) throw FatalError("~robot_id must be in [0, 65535]");
  if (p.map_frame.empty() || p.odom_frame.empty() || p.map_frame == p.odom_frame)
    throw FatalError("~map_frame and ~odom_frame must be two different, non-empty frames");
  return p;
}

struct Closure {
  std::size_t node = 0, anchor_node = 0, frame = 0, anchor_frame = 0, inliers = 0;
  Pose T_anchor_node = Pose::Identity();
};

struct Job {
  sensor_msgs::PointCloud2ConstPtr msg;
  std::size_t frame = 0;
};

class SegMapNode {
 public:
  SegMapNode(ros::NodeHandle& nh, ros::NodeHandle& pnh, Params params, NodeRunConfig cfg,
             std::unique_ptr<description::SegmentDescriber> describer)
      : nh_(nh), pnh_(pnh), p_(std::move(params)), cfg_(std::move(cfg)), describer_(std::move(describer)),
        queue_(static_cast<std::size_t>(p_.queue_size)) {
    localization::SegMapSystemConfig sc = cfg_.system;
    if (cfg_.export_map || p_.map_points) sc.map.keep_points = true;  // as segmap-localize online
    system_ = std::make_unique<localization::SegMapSystem>(sc, *describer_);
    lidar_mode_ = p_.odometry == "lidar";
    if (lidar_mode_) config::validate(cfg_.odometry);

    tf_buffer_ = std::make_unique<tf2_ros::Buffer>(ros::Duration(60.0));
    tf_listener_ = std::make_unique<tf2_ros::TransformListener>(*tf_buffer_, nh_, /*spin_thread=*/true);

    path_pub_ = pnh_.advertise<nav_msgs::Path>("path", 2, /*latch=*/true);
    closures_pub_ = pnh_.advertise<visualization_msgs::MarkerArray>("loop_closures", 2, true);
    segments_pub_ = pnh_.advertise<visualization_msgs::MarkerArray>("segments", 2, true);
    map_cloud_pub_ = pnh_.advertise<sensor_msgs::PointCloud2>("map_cloud", 1, true);
    if (p_.publish_segments)  // a subscriber that connects is logged (a map node misses what was sent before)
      segments_out_pub_ = pnh_.advertise<sensor_msgs::PointCloud2>(
          "segments_out", 1000,
          [](const ros::SingleSubscriberPublisher& s) {
            ROS_INFO_STREAM("segmap_node: ~segments_out: subscriber " << s.getSubscriberName() << " connected");
          },
          ros::SubscriberStatusCallback(), ros::VoidConstPtr(), false);
    if (describer_->can_reconstruct())
      reconstruction_pub_ = pnh_.advertise<sensor_msgs::PointCloud2>("map_reconstruction", 1, true);

    // The slow side (service, map timer) on its own queue and thread.
    ros::NodeHandle slow(pnh_);
    slow.setCallbackQueue(&slow_queue_);
    save_srv_ = slow.advertiseService("save_map", &SegMapNode::on_save_map, this);
    map_timer_ = slow.createWallTimer(ros::WallDuration(p_.map_publish_period_s), &SegMapNode::on_map_timer, this);
    slow_spinner_ = std::make_unique<ros::AsyncSpinner>(1, &slow_queue_);

    if (p_.odometry == "topic")
      odom_sub_ = nh_.subscribe(p_.odometry_topic, 1000, &SegMapNode::on_odometry, this,
                                ros::TransportHints().tcpNoDelay());
    cloud_sub_ = nh_.subscribe(p_.cloud_topic, static_cast<std::uint32_t>(p_.queue_size) + 2, &SegMapNode::on_cloud,
                               this, ros::TransportHints().tcpNoDelay());
    cloud_topic_ = cloud_sub_.getTopic();
    worker_ = std::thread([this] { work(); });
    slow_spinner_->start();
    ROS_INFO_STREAM("segmap_node: ready: clouds on " << cloud_sub_.getTopic() << ", odometry "
                    << (p_.odometry == "topic" ? "on " + odom_sub_.getTopic()
                                               : p_.odometry == "tf" ? "from /tf (" + p_.odom_frame + " -> cloud frame)"
                                                                     : std::string("from the LiDAR odometry"))
                    << ", descriptor " << describer_->name() << ", queue " << p_.queue_size);
  }

  ~SegMapNode() {
    queue_.close();
    odom_buffer_.cancel();
    if (worker_.joinable()) worker_.join();
  }
  SegMapNode(const SegMapNode&) = delete;
  SegMapNode& operator=(const SegMapNode&) = delete;

  /// Stops taking clouds, processes the ones queued, finishes the system, publishes and writes the final state.
  /// Returns the exit code.
  int shutdown() {
    cloud_sub_.shutdown();
    queue_.close();
    if (worker_.joinable()) worker_.join();
    odom_buffer_.cancel();
    odom_sub_.shutdown();
    map_timer_.stop();
    slow_spinner_->stop();
    if (fatal_) return 1;
    try {
      {
        std::lock_guard<std::mutex> lock(system_mutex_);
        system_->finish();
        finished_ = true;
      }
      publish_state(true);
      publish_map(true);
      if (!p_.final_path_csv.empty()) write_path_csv();
      if (!p_.final_closures_csv.empty()) write_closures_csv();
      if (p_.save_map_on_exit) ROS_INFO_STREAM("segmap_node: map saved to " << save_map());
    } catch (const std::exception& e) {
      ROS_FATAL_STREAM("segmap_node: " << one_line(e.what()));
      return 1;
    }
    ROS_INFO_STREAM("segmap_node: " << summary());
    // Let the latched and last messages leave before roscpp shuts down.
    ros::WallDuration(0.3).sleep();
    return 0;
  }

  bool fatal() const { return fatal_; }

 private:
  // --- callbacks (spinner thread): never block ---
  void on_cloud(const sensor_msgs::PointCloud2ConstPtr& msg) {
    const std::size_t frame = received_++;
    if (frame % static_cast<std::size_t>(cfg_.scan_stride) != 0) return;
    if (cfg_.max_scans > 0 && accepted_ >= static_cast<std::size_t>(cfg_.max_scans)) {
      if (!max_scans_warned_) ROS_WARN("segmap_node: max_scans (%d) reached: later clouds are ignored", cfg_.max_scans);
      max_scans_warned_ = true;
      return;
    }
    if (!queue_.push(Job{msg, frame})) {
      ++dropped_;
      ROS_WARN_THROTTLE(5.0, "segmap_node: dropped %zu clouds so far: the worker is behind (queue of %zu full)",
                        dropped_.load(), queue_.capacity());
      return;
    }
    ++accepted_;
  }

  void on_odometry(const nav_msgs::OdometryConstPtr& msg) {
    const std::optional<Pose> T = to_pose(msg->pose.pose);
    if (!T) {
      ++bad_odometry_;
      ROS_WARN_THROTTLE(5.0, "segmap_node: %zu odometry messages refused (non-finite or not a unit quaternion)",
                        bad_odometry_.load());
      return;
    }
    {
      std::lock_guard<std::mutex> lock(odom_frame_mutex_);
      if (odom_child_.empty()) odom_child_ = msg->child_frame_id;
      if (!odom_frame_warned_ && !msg->header.frame_id.empty() && msg->header.frame_id != p_.odom_frame) {
        ROS_WARN_STREAM("segmap_node: odometry frame '" << msg->header.frame_id << "' is not ~odom_frame '"
                        << p_.odom_frame << "': map -> " << p_.odom_frame << " is published as the correction of it");
        odom_frame_warned_ = true;
      }
    }
    if (!odom_buffer_.push(static_cast<std::int64_t>(msg->header.stamp.toNSec()), *T)) {
      ++bad_odometry_;
      ROS_WARN_THROTTLE(5.0, "segmap_node: %zu odometry messages refused (stamp not after the previous one)",
                        bad_odometry_.load());
    }
  }

  // --- worker ---
  void work() {
    Job job;
    while (queue_.pop(job)) {
      if (fatal_) continue;
      try {
        handle(job);
      } catch (const std::exception& e) {
        ROS_FATAL_STREAM("segmap_node: cloud " << job.frame << " (stamp " << stamp_text(job.msg->header.stamp)
                         << "): " << one_line(e.what()));
        fatal_ = true;
      }
    }
  }

  std::optional<Pose> pose_of(const sensor_msgs::PointCloud2& msg) {
    const ros::Duration timeout(p_.pose_timeout_s);
    if (p_.odometry == "tf") {
      try {
        const auto t = tf_buffer_->lookupTransform(p_.odom_frame, msg.header.frame_id, msg.header.stamp, timeout);
        return to_pose(t.transform);
      } catch (const tf2::TransformException& e) {
        last_pose_problem_ = e.what();
        return std::nullopt;
      }
    }
    const auto T = odom_buffer_.wait_for(static_cast<std::int64_t>(msg.header.stamp.toNSec()),
                                         std::chrono::milliseconds(static_cast<long>(p_.pose_timeout_s * 1000.0)));
    if (!T) {
      const auto newest = odom_buffer_.newest();
      last_pose_problem_ = newest ? "no odometry around the stamp (newest " + std::to_string(*newest) + " ns)"
                                  : "no odometry received on " + odom_sub_.getTopic();
      return std::nullopt;
    }
    std::string child;
    {
      std::lock_guard<std::mutex> lock(odom_frame_mutex_);
      child = odom_child_;
    }
    if (child.empty() || child == msg.header.frame_id) return T;
    // The odometry is of another frame (base_link): the cloud's frame in it, from /tf_static or /tf.
    if (!extrinsic_ || extrinsic_frames_ != child + " " + msg.header.frame_id) {
      try {
        const auto t = tf_buffer_->lookupTransform(child, msg.header.frame_id, ros::Time(0), timeout);
        extrinsic_ = to_pose(t.transform);
        extrinsic_frames_ = child + " " + msg.header.frame_id;
      } catch (const tf2::TransformException& e) {
        last_pose_problem_ = "odometry child frame '" + child + "' not linked to '" + msg.header.frame_id + "': " + e.what();
        return std::nullopt;
      }
      if (!extrinsic_) return std::nullopt;
    }
    return *T * *extrinsic_;
  }

  void handle(const Job& job) {
    const sensor_msgs::PointCloud2& msg = *job.msg;
    const std::int64_t stamp = static_cast<std::int64_t>(msg.header.stamp.toNSec());
    if (have_last_ && stamp <= last_stamp_) {
      ++out_of_order_;
      ROS_WARN_THROTTLE(5.0, "segmap_node: %zu clouds skipped: stamp not after the previous scan's",
                        out_of_order_.load());
      return;
    }
    std::optional<Pose> T_odom;
    if (!lidar_mode_) {
      T_odom = pose_of(msg);
      if (!T_odom) {
        ++no_pose_;
        ROS_WARN_STREAM_THROTTLE(5.0, "segmap_node: " << no_pose_.load() << " clouds skipped without a pose; the last: "
                                 << "cloud " << job.frame << " at " << stamp_text(msg.header.stamp) << ": "
                                 << one_line(last_pose_problem_));
        return;
      }
    }
    io::PointCloud2Options opt;
    opt.time_unit = p_.time_unit;
    io::RawScan raw;
    try {
      raw = io::decode_point_cloud2(view_of(msg), "cloud " + std::to_string(job.frame) + " on " + cloud_topic_, opt);
    } catch (const InputError& e) {
      ++bad_clouds_;
      ROS_WARN_STREAM_THROTTLE(5.0, "segmap_node: " << bad_clouds_.load() << " clouds refused; the last: " << one_line(e.what()));
      return;
    }
    const std::size_t nonfinite = drop_nonfinite(raw.points, raw.point_times);
    if (nonfinite) {
      nonfinite_ += nonfinite;
      ROS_WARN_THROTTLE(30.0, "segmap_node: %zu non-finite returns dropped so far", nonfinite_.load());
    }
    const bool deskew = p_.deskew == "true" || (p_.deskew == "auto" && !raw.point_times.empty());
    if (!have_last_) first_stamp_ = msg.header.stamp;
    const double time = (msg.header.stamp - first_stamp_).toSec();

    PointCloud points = std::move(raw.points);
    if (lidar_mode_) {
      if (!lidar_) {
        odometry::LidarOdometryConfig oc = cfg_.odometry;
        oc.deskew = oc.deskew && deskew;
        lidar_ = std::make_unique<odometry::LidarOdometry>(oc, Pose::Identity());
      }
      const std::vector<float> tau = raw.point_times.empty() ? std::vector<float>{} : revolution_fractions(raw.point_times);
      PointCloud registered;
      const odometry::OdometryResult r = lidar_->process(points, time, tau.empty() ? nullptr : &tau, &registered);
      points.swap(registered);
      T_odom = r.pose;
    } else if (deskew && have_last_) {
      const Pose motion = io::revolution_motion(last_T_odom_, *T_odom, time - last_time_, cfg_.odometry.revolution_s);
      io::deskew_scan(points,
                           raw.point_times.empty() ? io::revolution_times_from_azimuth(points)
                                                   : revolution_fractions(raw.point_times),
                           motion);
    }
    have_last_ = true;
    last_stamp_ = stamp;
    last_time_ = time;
    last_T_odom_ = *T_odom;
    cloud_frame_ = msg.header.frame_id;

    localization::ScanReport rep;
    PoseList est;
    std::vector<SegmentRecord> new_segments;
    {
      std::lock_guard<std::mutex> lock(system_mutex_);
      rep = system_->process({&points, nullptr, *T_odom, time, job.frame, std::nullopt});
      stamps_.push_back(msg.header.stamp);
      frames_.push_back(job.frame);
      index_of_frame_[job.frame] = frames_.size() - 1;
      if (p_.publish_segments && rep.segments_inserted > 0) new_segments = take_new_segments(rep.segments_inserted);
      if (rep.closure.added) {
        Closure c;
        c.node = rep.node, c.anchor_node = rep.closure.anchor_node, c.frame = job.frame, c.anchor_frame = rep.anchor_frame;
        c.inliers = rep.localization.inliers, c.T_anchor_node = rep.closure.T_anchor_node;
        closures_.push_back(c);
      }
      if (rep.segments_inserted || rep.segments_moved || rep.closure.optimized) map_dirty_ = true;
    }
    ++processed_;
    if (!new_segments.empty()) {
      // ~segments_out: the segments this scan added to the map, one segment cloud (segment_messages.hpp).
      sensor_msgs::PointCloud2 out = to_cloud_msg(encode_segment_cloud(new_segments, describer_->dim()),
                                                  static_cast<std::uint32_t>(new_segments.size()), p_.odom_frame);
      out.header.stamp = msg.header.stamp;
      segments_out_pub_.publish(out);
      segments_published_ += new_segments.size();
    }
    publish_state(rep.closure.added || rep.closure.optimized);
    ROS_INFO_THROTTLE(10.0, "segmap_node: %zu scans, %zu loop closures, %zu map segments, %zu clouds dropped",
                      processed_.load(), closures_.size(), system_->map().size(), dropped_.load());
  }

  /// The `count` segments the last process() inserted into the map (the newest live slots whose ids were not
  /// handed out before: an insert appends, and a compaction keeps the order), with their describing scan's
  /// odometry pose. Under system_mutex_.
  std::vector<SegmentRecord> take_new_segments(std::size_t count) {
    const recognition::SegmentMap& map = system_->map();
    const PoseList& od = system_->odometry();
    std::vector<SegmentRecord> out;
    for (std::size_t s = map.slots(); s-- > 0 && out.size() < count;) {
      const auto slot = static_cast<std::uint32_t>(s);
      if (!map.alive(slot) || published_ids_.count(map.id(slot))) continue;
      const recognition::MapEntry e = map.entry(slot);
      SegmentRecord r;
      r.centroid = e.centroid.cast<float>();
      r.id = e.id;
      r.frame = static_cast<std::uint32_t>(e.frame);
      r.time = e.time;
      const auto it = index_of_frame_.find(static_cast<std::size_t>(e.frame));
      r.T_odom_sensor = it != index_of_frame_.end() && it->second < od.size() ? od[it->second] : od.back();
      r.robot = static_cast<std::uint16_t>(p_.robot_id);
      r.semantic_class = e.semantic_class;
      r.descriptor = map.descriptor(slot);
      published_ids_.insert(e.id);
      out.push_back(std::move(r));
    }
    std::reverse(out.begin(), out.end());
    return out;
  }

  // --- publishing ---
  /// The path, map -> odom (and odom -> cloud with the LiDAR odometry), and with `closures` the closure markers.
  void publish_state(bool closures) {
    PoseList est, od;
    std::vector<ros::Time> stamps;
    std::vector<Closure> cl;
    {
      std::lock_guard<std::mutex> lock(system_mutex_);
      if (stamps_.empty()) return;
      est = system_->poses();
      od = system_->odometry();
      stamps = stamps_;
      if (closures) cl = closures_;
    }
    const ros::Time last = stamps.back();
    std::vector<geometry_msgs::TransformStamped> tfs;
    geometry_msgs::TransformStamped t;
    t.header.stamp = last;
    t.header.frame_id = p_.map_frame;
    t.child_frame_id = p_.odom_frame;
    t.transform = to_transform_msg(est.back() * od.back().inverse());
    tfs.push_back(t);
    if (lidar_mode_ && p_.publish_odom_tf && !cloud_frame_.empty()) {
      t.header.frame_id = p_.odom_frame;
      t.child_frame_id = cloud_frame_;
      t.transform = to_transform_msg(od.back());
      tfs.push_back(t);
    }
    tf_broadcaster_.sendTransform(tfs);

    nav_msgs::Path path;
    path.header.stamp = last;
    path.header.frame_id = p_.map_frame;
    path.poses.resize(est.size());
    for (std::size_t i = 0; i < est.size(); ++i) {
      path.poses[i].header.stamp = stamps[i];
      path.poses[i].header.frame_id = p_.map_frame;
      path.poses[i].pose = to_pose_msg(est[i]);
    }
    path_pub_.publish(path);

    if (closures && !cl.empty()) {
      visualization_msgs::MarkerArray arr;
      visualization_msgs::Marker m;
      m.header = path.header;
      m.ns = "loop_closures";
      m.id = 0;
      m.type = visualization_msgs::Marker::LINE_LIST;
      m.action = visualization_msgs::Marker::ADD;
      m.pose.orientation.w = 1.0;
      m.scale.x = 0.25;
      m.color.r = 0.1f, m.color.g = 0.9f, m.color.b = 0.2f, m.color.a = 1.0f;
      for (const Closure& c : cl) {
        for (std::size_t n : {c.anchor_node, c.node}) {
          geometry_msgs::Point q;
          q.x = est[n].translation().x(), q.y = est[n].translation().y(), q.z = est[n].translation().z();
          m.points.push_back(q);
        }
      }
      arr.markers.push_back(m);
      closures_pub_.publish(arr);
    }
  }

  // Map timer (slow thread): the segments on every change; the map cloud when it changed and someone listens (or
  // listens again: latched, so a new subscriber gets the last one at once); the reconstruction likewise, at most
  // every ~reconstruction_period (it runs the CNN's decoder over the whole map, and holds the CNN while it does).
  void on_map_timer(const ros::WallTimerEvent&) {
    const bool dirty = map_dirty_.exchange(false);
    if (dirty) stale_cloud_ = stale_reconstruction_ = true;
    const bool cloud = stale_cloud_ && map_cloud_pub_.getNumSubscribers() > 0;
    const bool recon = stale_reconstruction_ && reconstruction_pub_ && reconstruction_pub_.getNumSubscribers() > 0 &&
                       (ros::WallTime::now() - last_reconstruction_).toSec() >= p_.reconstruction_period_s;
    if (!dirty && !cloud && !recon) return;
    try {
      publish_map(false);
    } catch (const std::exception& e) {
      ROS_ERROR_STREAM("segmap_node: map not published: " << one_line(e.what()));
    }
  }

  /// ~segments, and (see on_map_timer) ~map_cloud and ~map_reconstruction, from a snapshot of the map in the map
  /// frame. `final`: after finish(), the map cloud whoever listens.
  void publish_map(bool final) {
    const bool cloud = cfg_.export_map && (final || map_cloud_pub_.getNumSubscribers() > 0);
    const bool reconstruct =
        cfg_.export_map && reconstruction_pub_ && reconstruction_pub_.getNumSubscribers() > 0 &&
        (final || (ros::WallTime::now() - last_reconstruction_).toSec() >= p_.reconstruction_period_s);
    MapSnapshot snap;
    ros::Time stamp;
    {
      std::lock_guard<std::mutex> lock(system_mutex_);
      snap = corrected_map_snapshot(*system_, finished_, cloud || reconstruct, reconstruct);
      stamp = stamps_.empty() ? ros::Time(0) : stamps_.back();
    }
    visualization_msgs::MarkerArray arr;
    visualization_msgs::Marker m;
    m.header.stamp = stamp;
    m.header.frame_id = p_.map_frame;
    m.ns = "segments";
    m.id = 0;
    m.type = visualization_msgs::Marker::SPHERE_LIST;
    m.action = snap.centroids.empty() ? visualization_msgs::Marker::DELETE : visualization_msgs::Marker::ADD;
    m.pose.orientation.w = 1.0;
    m.scale.x = m.scale.y = m.scale.z = 0.6;
    m.color.a = 1.0f;
    for (std::size_t i = 0; i < snap.centroids.size(); ++i) {
      geometry_msgs::Point q;
      q.x = snap.centroids[i].x(), q.y = snap.centroids[i].y(), q.z = snap.centroids[i].z();
      m.points.push_back(q);
      std_msgs::ColorRGBA c;
      c.a = 1.0f;
      switch (snap.classes[i]) {  // io/semantic_classes.hpp: 0 other, 1 vehicle, 2 building; -1 unknown
        case 1: c.r = 0.9f, c.g = 0.2f, c.b = 0.2f; break;
        case 2: c.r = 0.3f, c.g = 0.5f, c.b = 0.95f; break;
        case 0: c.r = 0.95f, c.g = 0.8f, c.b = 0.2f; break;
        default: c.r = 0.95f, c.g = 0.6f, c.b = 0.1f; break;
      }
      m.colors.push_back(c);
    }
    arr.markers.push_back(m);
    segments_pub_.publish(arr);

    if (cloud) {
      // At most ~map_cloud_max_points: every k-th point of each segment.
      const std::size_t total = snap.total_points(), cap = static_cast<std::size_t>(p_.map_cloud_max_points);
      const std::size_t k = total > cap ? (total + cap - 1) / cap : 1;
      PointCloud pts;
      pts.reserve(total / k + snap.points.size());
      for (std::size_t i = 0; i < snap.points.size(); ++i)
        for (std::size_t j = 0; j < snap.points[i].size(); j += k) {
          const auto& q = snap.points[i][j];
          pts.push_back({q.x(), q.y(), q.z(), static_cast<float>(snap.ids[i] % (1u << 24))});
        }
      sensor_msgs::PointCloud2 msg = to_cloud_msg(pts, p_.map_frame);
      msg.header.stamp = stamp;
      map_cloud_pub_.publish(msg);
      stale_cloud_ = false;
    }
    if (reconstruct && !snap.points.empty()) {
      std::vector<const std::vector<Eigen::Vector3f>*> ptrs;
      for (const auto& seg : snap.points) ptrs.push_back(&seg);
      const auto rec = describer_->reconstruct(ptrs, snap.descriptors, static_cast<float>(cfg_.reconstruction_threshold));
      PointCloud pts;
      for (std::size_t i = 0; i < rec.size(); ++i)
        for (const auto& q : rec[i]) pts.push_back({q.x(), q.y(), q.z(), static_cast<float>(snap.ids[i] % (1u << 24))});
      sensor_msgs::PointCloud2 msg = to_cloud_msg(pts, p_.map_frame);
      msg.header.stamp = stamp;
      reconstruction_pub_.publish(msg);
      stale_reconstruction_ = false;
      last_reconstruction_ = ros::WallTime::now();
    }
  }

  // --- map file ---
  std::string save_map() {
    std::optional<recognition::SegmentMap> copy;
    PoseList est;
    {
      std::lock_guard<std::mutex> lock(system_mutex_);
      copy.emplace(corrected_map_copy(*system_, finished_));
      est = system_->poses();
    }
    const fs::path path = fs::absolute(p_.map_file);
    localization::save_map_file(path, *copy, describer_->signature(), est, p_.map_points,
                                "segmap_node online, clouds on " + cloud_topic_);
    return path.string();
  }

  bool on_save_map(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
    try {
      res.message = save_map();
      res.success = true;
      ROS_INFO_STREAM("segmap_node: map saved to " << res.message);
    } catch (const std::exception& e) {
      res.success = false;
      res.message = one_line(e.what());
      ROS_ERROR_STREAM("segmap_node: ~save_map: " << res.message);
    }
    return true;
  }

  // --- final files ---
  void write_path_csv() {
    const PoseList est = system_->poses();
    std::string s = "frame,stamp,x,y,z,qx,qy,qz,qw\n";
    for (std::size_t i = 0; i < est.size(); ++i)
      s += std::to_string(frames_[i]) + "," + stamp_text(stamps_[i]) + "," + pose_csv(est[i]) + "\n";
    io::write_file_atomic(p_.final_path_csv, s);
  }

  void write_closures_csv() {
    std::string s = "query_frame,anchor_frame,query_stamp,anchor_stamp,inliers,x,y,z,qx,qy,qz,qw\n";
    for (const Closure& c : closures_)
      s += std::to_string(c.frame) + "," + std::to_string(c.anchor_frame) + "," + stamp_text(stamps_[c.node]) + "," +
           stamp_text(stamps_[c.anchor_node]) + "," + std::to_string(c.inliers) + "," + pose_csv(c.T_anchor_node) + "\n";
    io::write_file_atomic(p_.final_closures_csv, s);
  }

  std::string summary() const {
    std::ostringstream s;
    s << "clouds received " << received_.load() << ", scans processed " << processed_.load() << ", dropped (queue full) "
      << dropped_.load() << ", without a pose " << no_pose_.load() << ", out of order " << out_of_order_.load()
      << ", refused clouds " << bad_clouds_.load() << ", refused odometry " << bad_odometry_.load()
      << ", non-finite returns dropped " << nonfinite_.load() << "; loop closures " << closures_.size()
      << ", map segments " << system_->map().size();
    if (p_.publish_segments) s << ", segments published " << segments_published_.load();
    return s.str();
  }

  ros::NodeHandle& nh_;
  ros::NodeHandle& pnh_;
  Params p_;
  NodeRunConfig cfg_;
  std::unique_ptr<description::SegmentDescriber> describer_;
  std::unique_ptr<localization::SegMapSystem> system_;
  bool lidar_mode_ = false;

  BoundedQueue<Job> queue_;
  StampedPoseBuffer odom_buffer_;
  std::mutex odom_frame_mutex_;
  std::string odom_child_;
  bool odom_frame_warned_ = false;
  std::unique_ptr<tf2_ros::Buffer> tf_buffer_;
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;
  tf2_ros::TransformBroadcaster tf_broadcaster_;

  // Worker state (the worker's alone).
  std::unique_ptr<odometry::LidarOdometry> lidar_;
  std::optional<Pose> extrinsic_;
  std::string extrinsic_frames_, last_pose_problem_, cloud_frame_;
  std::string cloud_topic_;  ///< resolved, set before the worker starts
  bool have_last_ = false;
  std::int64_t last_stamp_ = 0;
  double last_time_ = 0;
  Pose last_T_odom_ = Pose::Identity();
  ros::Time first_stamp_;

  // Guarded by system_mutex_: the system, the stamps and frames of its scans, the closures.
  std::mutex system_mutex_;
  std::vector<ros::Time> stamps_;
  std::vector<std::size_t> frames_;
  std::vector<Closure> closures_;
  std::unordered_map<std::size_t, std::size_t> index_of_frame_;  ///< frame -> scan index
  std::unordered_set<std::uint64_t> published_ids_;            ///< segments sent on ~segments_out
  bool finished_ = false;

  std::atomic<bool> map_dirty_{false}, fatal_{false};
  std::atomic<std::size_t> received_{0}, accepted_{0}, processed_{0}, dropped_{0}, no_pose_{0}, out_of_order_{0},
      bad_clouds_{0}, bad_odometry_{0}, nonfinite_{0}, segments_published_{0};
  bool max_scans_warned_ = false;
  // Map timer state (slow thread, then main after it stopped).
  bool stale_cloud_ = true, stale_reconstruction_ = true;
  ros::WallTime last_reconstruction_;

  ros::Publisher path_pub_, closures_pub_, segments_pub_, map_cloud_pub_, reconstruction_pub_, segments_out_pub_;
  ros::Subscriber cloud_sub_, odom_sub_;
  ros::CallbackQueue slow_queue_;
  ros::ServiceServer save_srv_;
  ros::WallTimer map_timer_;
  std::unique_ptr<ros::AsyncSpinner> slow_spinner_;
  std::thread worker_;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "segmap_node", ros::init_options::NoSigintHandler);
  install_shutdown_signals();

  ros::NodeHandle nh, pnh("~");
  std::unique_ptr<SegMapNode> node;
  try {
    Params p = read_params(pnh);
    NodeRunConfig cfg = load_node_config(p.config, p.model, p.overrides, "segmap_node");
    if (p.map_points && !cfg.export_map) throw FatalError("~map_points needs export_map: true (the map keeps its points)");
    std::unique_ptr<description::SegmentDescriber> describer = make_node_describer(cfg, p.model);
    node = std::make_unique<SegMapNode>(nh, pnh, std::move(p), std::move(cfg), std::move(describer));
  } catch (const std::exception& e) {
    ROS_FATAL_STREAM("segmap_node: " << one_line(e.what()));
    ros::shutdown();
    return 1;
  }

  ros::AsyncSpinner spinner(1);  // the global queue: cloud and odometry callbacks (and tf's listener has its own)
  spinner.start();
  while (!shutdown_requested() && ros::ok() && !node->fatal()) ros::WallDuration(0.05).sleep();
  if (shutdown_requested()) ROS_INFO("segmap_node: signal received: finishing");
  const int code = node->shutdown();
  spinner.stop();
  node.reset();
  ros::shutdown();
  return code;
}
