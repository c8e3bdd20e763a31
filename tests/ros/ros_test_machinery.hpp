#pragma once
// The machinery of the ROS tests (tests/ros): a loopback rosmaster shared by the process, children, the player's
// helpers. Shared by test_segmap_node.cpp and test_multi_robot_ros.cpp (one executable, so one RosSession:
// the functions are inline and RosSession::get()'s static is one object across the translation units).


#include <chrono>
#include <csignal>
#include <cstdlib>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#define CATCH_CONFIG_EXTERNAL_INTERFACES
#include <catch2/catch.hpp>
#include <nav_msgs/Odometry.h>
#include <nav_msgs/Path.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_srvs/Trigger.h>
#include <tf2_msgs/TFMessage.h>
#include <visualization_msgs/MarkerArray.h>

#include "segmap/io/kitti.hpp"
#include "segmap/localization/map_file.hpp"
#include "node_support.hpp"
#include "ros_convert.hpp"
#include "test_support.hpp"

using namespace segmap;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace segmap_ros_test {


inline const std::string kSimConfig = std::string(SEGMAP_SOURCE_DIR) + "/configs/sim/tiny.yaml";
inline const std::string kLocalizeConfig = std::string(SEGMAP_SOURCE_DIR) + "/configs/localize/sim.yaml";

inline std::string read(const fs::path& p) {
  std::ifstream f(p);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

inline std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::istringstream in(s);
  for (std::string c; std::getline(in, c, sep);) out.push_back(c);
  return out;
}

/// A TCP port on 127.0.0.1 that was free a moment ago.
inline int free_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  REQUIRE(fd >= 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  REQUIRE(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0);
  socklen_t len = sizeof a;
  REQUIRE(::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) == 0);
  ::close(fd);
  return ntohs(a.sin_port);
}

inline bool port_open(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  const bool ok = ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  ::close(fd);
  return ok;
}

/// A child process (argv[0] a path), its stdout and stderr into `log`; killed (SIGKILL) if still running at
/// destruction.
class Child {
 public:
  Child(const std::vector<std::string>& argv, const fs::path& log) : log_(log) {
    pid_ = ::fork();
    REQUIRE(pid_ >= 0);
    if (pid_ == 0) {
      const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (fd >= 0) {
        ::dup2(fd, 1);
        ::dup2(fd, 2);
        ::close(fd);
      }
      ::setpgid(0, 0);  // its own group: a Ctrl-C of the test does not reach it twice
      // As from a terminal: a test started in the background inherits SIGINT ignored, which Python keeps.
      ::signal(SIGINT, SIG_DFL);
      ::signal(SIGTERM, SIG_DFL);
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);  // a test killed outright leaves no node or master behind
      std::vector<char*> args;
      for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
      args.push_back(nullptr);
      ::execv(args[0], args.data());
      std::_Exit(127);
    }
  }
  ~Child() {
    if (running()) {
      ::kill(pid_, SIGKILL);
      int st = 0;
      ::waitpid(pid_, &st, 0);
    }
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  bool running() {
    if (exited_) return false;
    int st = 0;
    const pid_t r = ::waitpid(pid_, &st, WNOHANG);
    if (r == pid_) {
      exited_ = true;
      status_ = st;
      return false;
    }
    return true;
  }
  /// Waits up to `timeout` for the exit; the exit code (128 + signal when killed), or nullopt when still running.
  std::optional<int> wait(std::chrono::duration<double> timeout) {
    const auto end = Clock::now() + timeout;
    while (running() && Clock::now() < end) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (!exited_) return std::nullopt;
    return WIFEXITED(status_) ? WEXITSTATUS(status_) : 128 + WTERMSIG(status_);
  }
  void signal(int sig) { ::kill(pid_, sig); }
  std::string log() const { return read(log_); }

 private:
  fs::path log_;
  pid_t pid_ = -1;
  bool exited_ = false;
  int status_ = 0;
};

/// rosmaster --core on a free port of 127.0.0.1, and the environment every ROS process of the test shares
/// (this one's roscpp and the children).
class LoopbackMaster {
 public:
  explicit LoopbackMaster(const fs::path& dir) {
    fs::create_directories(dir / "ros_home");
    fs::create_directories(dir / "ros_log");
    port_ = free_port();
    uri_ = "http://127.0.0.1:" + std::to_string(port_);
    ::setenv("ROS_MASTER_URI", uri_.c_str(), 1);
    ::setenv("ROS_IP", "127.0.0.1", 1);
    ::setenv("ROS_HOSTNAME", "127.0.0.1", 1);
    ::setenv("ROS_HOME", (dir / "ros_home").c_str(), 1);
    ::setenv("ROS_LOG_DIR", (dir / "ros_log").c_str(), 1);
    ::setenv("ROSCONSOLE_STDOUT_LINE_BUFFERED", "1", 1);
    ::unsetenv("ROS_NAMESPACE");
    master_ = std::make_unique<Child>(
        std::vector<std::string>{"/usr/bin/rosmaster", "--core", "-p", std::to_string(port_)}, dir / "rosmaster.log");
    const auto end = Clock::now() + std::chrono::seconds(20);
    while (!port_open(port_) && Clock::now() < end && master_->running())
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    INFO(master_->log());
    REQUIRE(port_open(port_));
  }
  ~LoopbackMaster() {
    master_->signal(SIGTERM);
    master_->wait(std::chrono::seconds(5));
  }
  const std::string& uri() const { return uri_; }

 private:
  int port_ = 0;
  std::string uri_;
  std::unique_ptr<Child> master_;
};

/// The node's command line: its name (private parameters stay on the master after a node exits, so every run
/// of this test gets a name of its own) and `_param:=value` private parameters.
inline std::vector<std::string> node_argv(const std::string& name, const std::vector<std::string>& params) {
  std::vector<std::string> a{test::app_path("segmap_node"), "__name:=" + name};
  a.insert(a.end(), params.begin(), params.end());
  return a;
}

/// Lines of `log` that rosconsole printed at FATAL.
inline std::vector<std::string> fatal_lines(const std::string& log) {
  std::vector<std::string> out;
  for (const auto& l : split(log, '\n'))
    if (l.find("[FATAL]") != std::string::npos) out.push_back(l);
  return out;
}

// What the test process hears from one node (its private topics; /tf when asked).
struct Listener {
  std::mutex m;
  std::size_t path_size = 0;
  nav_msgs::Path path;
  visualization_msgs::MarkerArray closures;
  std::size_t map_cloud_points = 0, reconstruction_points = 0;
  std::string map_cloud_frame;
  std::map<std::string, geometry_msgs::TransformStamped> tf;  ///< the latest, by "parent child"
  ros::Subscriber path_sub, closures_sub, map_sub, reconstruction_sub, tf_sub;

  Listener(ros::NodeHandle& nh, const std::string& node, bool listen_tf) {
    path_sub = nh.subscribe<nav_msgs::Path>(
        "/" + node + "/path", 10, boost::function<void(const nav_msgs::PathConstPtr&)>([this](const nav_msgs::PathConstPtr& msg) {
          std::lock_guard<std::mutex> l(m);
          path_size = msg->poses.size();
          path = *msg;
        }));
    closures_sub = nh.subscribe<visualization_msgs::MarkerArray>(
        "/" + node + "/loop_closures", 10,
        boost::function<void(const visualization_msgs::MarkerArrayConstPtr&)>(
            [this](const visualization_msgs::MarkerArrayConstPtr& msg) {
              std::lock_guard<std::mutex> l(m);
              closures = *msg;
            }));
    map_sub = nh.subscribe<sensor_msgs::PointCloud2>(
        "/" + node + "/map_cloud", 2,
        boost::function<void(const sensor_msgs::PointCloud2ConstPtr&)>([this](const sensor_msgs::PointCloud2ConstPtr& msg) {
          std::lock_guard<std::mutex> l(m);
          map_cloud_points = std::size_t(msg->width) * msg->height;
          map_cloud_frame = msg->header.frame_id;
        }));
    reconstruction_sub = nh.subscribe<sensor_msgs::PointCloud2>(
        "/" + node + "/map_reconstruction", 2,
        boost::function<void(const sensor_msgs::PointCloud2ConstPtr&)>([this](const sensor_msgs::PointCloud2ConstPtr& msg) {
          std::lock_guard<std::mutex> l(m);
          reconstruction_points = std::size_t(msg->width) * msg->height;
        }));
    if (listen_tf)
      tf_sub = nh.subscribe<tf2_msgs::TFMessage>(
          "/tf", 100, boost::function<void(const tf2_msgs::TFMessageConstPtr&)>([this](const tf2_msgs::TFMessageConstPtr& msg) {
            std::lock_guard<std::mutex> l(m);
            for (const auto& t : msg->transforms) tf[t.header.frame_id + " " + t.child_frame_id] = t;
          }));
  }
  /// Waits up to `timeout` for `done()` (called with the mutex held).
  template <class F>
  bool wait(F done, std::chrono::duration<double> timeout) {
    const auto end = Clock::now() + timeout;
    for (;;) {
      {
        std::lock_guard<std::mutex> l(m);
        if (done()) return true;
      }
      if (Clock::now() > end) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }
};

/// How the player gives the node its poses.
enum class PoseFeed { kOdometryTopic, kTf, kNone };

/// The drive's first `n` scans to the node: the pose (nav_msgs/Odometry on /odom or odom -> velodyne on /tf) then
/// the cloud (/points, frame velodyne) of each scan, stamped 1e9 s + the drive's time, at most 50 Hz, the next scan
/// only once the node's path holds this one (so that nothing is dropped and the run is deterministic). Waits for the
/// node to be subscribed first. Returns the stamps.
inline std::vector<ros::Time> play(ros::NodeHandle& nh, Child& node, Listener& heard, const io::KittiSequence& gt,
                            const io::KittiSequence& odo, std::size_t n, PoseFeed feed) {
  ros::Publisher clouds = nh.advertise<sensor_msgs::PointCloud2>("/points", 4);
  ros::Publisher odom, tf;
  if (feed == PoseFeed::kOdometryTopic) odom = nh.advertise<nav_msgs::Odometry>("/odom", 50);
  if (feed == PoseFeed::kTf) tf = nh.advertise<tf2_msgs::TFMessage>("/tf", 50);
  {
    const auto end = Clock::now() + std::chrono::seconds(60);
    const auto ready = [&] {
      return clouds.getNumSubscribers() > 0 && (!odom || odom.getNumSubscribers() > 0) &&
             (!tf || tf.getNumSubscribers() > 0) && heard.path_sub.getNumPublishers() > 0;
    };
    while (!ready() && node.running() && Clock::now() < end) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    INFO(node.log());
    REQUIRE(node.running());
    REQUIRE(ready());
  }
  const ros::Time t0(1.0e9);
  std::vector<ros::Time> stamps;
  ros::WallRate rate(50.0);
  const auto play0 = Clock::now();
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t f = gt.frames()[i];
    const ros::Time stamp = t0 + ros::Duration(gt.time(f));
    stamps.push_back(stamp);
    if (odom) {
      nav_msgs::Odometry o;
      o.header.stamp = stamp;
      o.header.frame_id = "odom";
      o.child_frame_id = "velodyne";
      o.pose.pose = ros_node::to_pose_msg(odo.pose_velo(f));
      odom.publish(o);
    }
    if (tf) {
      tf2_msgs::TFMessage m;
      geometry_msgs::TransformStamped t;
      t.header.stamp = stamp;
      t.header.frame_id = "odom";
      t.child_frame_id = "velodyne";
      t.transform = ros_node::to_transform_msg(odo.pose_velo(f));
      m.transforms.push_back(t);
      tf.publish(m);
    }
    const io::Scan scan = gt.read_scan(f, false);
    sensor_msgs::PointCloud2 c = ros_node::to_cloud_msg(scan.points, "velodyne");
    c.header.stamp = stamp;
    clouds.publish(c);
    const bool got = heard.wait([&] { return heard.path_size >= i + 1 || !node.running(); }, std::chrono::seconds(30));
    INFO("scan " << i << "\n" << node.log());
    REQUIRE(got);
    std::lock_guard<std::mutex> l(heard.m);
    REQUIRE(heard.path_size == i + 1);
    rate.sleep();
  }
  WARN("played " << n << " scans in " << std::chrono::duration<double>(Clock::now() - play0).count() << " s");
  return stamps;
}

/// SIGINT, then the exit within a few seconds with code 0 and no FATAL line.
inline void interrupt(Child& node) {
  const auto sig0 = Clock::now();
  node.signal(SIGINT);
  const auto code = node.wait(std::chrono::seconds(10));
  const double exit_s = std::chrono::duration<double>(Clock::now() - sig0).count();
  INFO(node.log());
  REQUIRE(code.has_value());
  CHECK(*code == 0);
  CHECK(exit_s < 5.0);
  WARN("segmap_node exited " << exit_s << " s after SIGINT");
  CHECK(fatal_lines(node.log()).empty());
}

/// The rows of ~final_path_csv: frame and pose.
inline std::vector<std::pair<std::size_t, Pose>> read_node_path(const fs::path& csv) {
  const auto rows = split(read(csv), '\n');
  REQUIRE(!rows.empty());
  CHECK(rows[0] == "frame,stamp,x,y,z,qx,qy,qz,qw");
  std::vector<std::pair<std::size_t, Pose>> out;
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const auto v = split(rows[i], ',');
    REQUIRE(v.size() == 9);
    Pose P = Pose::Identity();
    P.translation() = Eigen::Vector3d(std::stod(v[2]), std::stod(v[3]), std::stod(v[4]));
    P.linear() = Eigen::Quaterniond(std::stod(v[8]), std::stod(v[5]), std::stod(v[6]), std::stod(v[7])).toRotationMatrix();
    out.emplace_back(std::stoul(v[0]), P);
  }
  return out;
}

/// The worst position and rotation difference between the node's path and segmap-localize's poses_optimized.txt
/// (KITTI cam0 convention: back to the velodyne frame with calib Tr, as segmap-localize wrote it), optionally both
/// taken relative to their first pose. Checks the frames.
inline std::pair<double, double> path_difference(const std::vector<std::pair<std::size_t, Pose>>& node, const fs::path& offline,
                                          const io::KittiSequence& gt, bool relative) {
  const PoseList off_cam = io::read_poses(offline / "poses_optimized.txt");
  REQUIRE(off_cam.size() == node.size());
  const Pose Q0 = io::velo_pose_from_cam0(off_cam[0], gt.calibration().Tr);
  double worst_m = 0, worst_rad = 0;
  for (std::size_t i = 0; i < node.size(); ++i) {
    CHECK(node[i].first == gt.frames()[i]);
    Pose P = node[i].second;
    Pose Q = io::velo_pose_from_cam0(off_cam[i], gt.calibration().Tr);
    if (relative) P = node[0].second.inverse() * P, Q = Q0.inverse() * Q;
    worst_m = std::max(worst_m, (P.translation() - Q.translation()).norm());
    worst_rad = std::max(worst_rad, Eigen::AngleAxisd(P.linear().transpose() * Q.linear()).angle());
  }
  return {worst_m, worst_rad};
}

inline fs::path simulate(const test::TempDir& tmp) {
  // The tiny drive (566 scans), motion-compensated so that neither side de-skews.
  const fs::path sim = tmp / "sim";
  const auto r = test::run_command(test::app_path("segmap-simulate") + " --quiet --config " + kSimConfig +
                                   " --set sensor.azimuth_steps=1000 --set sensor.motion_distortion=false --out " +
                                   sim.string() + " --sequence 00");
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  return sim;
}

inline void localize_offline(const fs::path& sim, const fs::path& out, const std::string& extra) {
  const auto r = test::run_command(test::app_path("segmap-localize") + " --kitti " + sim.string() +
                                   " --sequence 00 --config " + kLocalizeConfig + " --mode online " + extra +
                                   " --no-plots --no-viewer --out " + out.string());
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
}

/// One master and one roscpp session for the whole test process: roscpp cannot be initialised again after
/// ros::shutdown(), so every test case of a process shares them (under ctest each test case is a process of its
/// own). The master and its ROS_HOME live in a temporary folder until the process ends; the listener below shuts
/// roscpp down when the run ends, before the statics go.
class RosSession {
 public:
  static RosSession& get() {
    static RosSession session;
    return session;
  }
  /// The master's environment is set for this process and its children once this has been called.
  const LoopbackMaster& master() const { return *master_; }
  /// This process as a ROS node (the player and listener).
  void init_node() {
    if (initialised_) return;
    std::map<std::string, std::string> remap{{"__master", master_->uri()}, {"__ip", "127.0.0.1"}};
    ros::init(remap, "segmap_node_test_player", ros::init_options::NoSigintHandler | ros::init_options::NoRosout);
    initialised_ = true;
  }
  void shutdown() {
    if (initialised_ && ros::isStarted()) ros::shutdown();
  }

 private:
  RosSession() : dir_("segmap-ros-master"), master_(std::make_unique<LoopbackMaster>(dir_.path())) {}
  test::TempDir dir_;
  std::unique_ptr<LoopbackMaster> master_;
  bool initialised_ = false;
};

}  // namespace segmap_ros_test
