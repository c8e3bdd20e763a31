// segmap_node live on loopback (docs/ros.md, "What the test checks"): a simulated drive played to the node
// through roscpp by the test itself, one scan at a time, against segmap-localize --mode online on the same
// drive and config; ~save_map, SIGINT, and bad parameters. Everything on 127.0.0.1: a rosmaster of our own on a
// free port, ROS_IP / ROS_HOSTNAME 127.0.0.1, ROS_HOME and ROS_LOG_DIR in the test's temporary folder.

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

namespace {

const std::string kSimConfig = std::string(SEGMAP_SOURCE_DIR) + "/configs/sim/tiny.yaml";
const std::string kLocalizeConfig = std::string(SEGMAP_SOURCE_DIR) + "/configs/localize/sim.yaml";

std::string read(const fs::path& p) {
  std::ifstream f(p);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::istringstream in(s);
  for (std::string c; std::getline(in, c, sep);) out.push_back(c);
  return out;
}

/// A TCP port on 127.0.0.1 that was free a moment ago.
int free_port() {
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

bool port_open(int port) {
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
std::vector<std::string> node_argv(const std::string& name, const std::vector<std::string>& params) {
  std::vector<std::string> a{test::app_path("segmap_node"), "__name:=" + name};
  a.insert(a.end(), params.begin(), params.end());
  return a;
}

/// Lines of `log` that rosconsole printed at FATAL.
std::vector<std::string> fatal_lines(const std::string& log) {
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
std::vector<ros::Time> play(ros::NodeHandle& nh, Child& node, Listener& heard, const io::KittiSequence& gt,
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
void interrupt(Child& node) {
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
std::vector<std::pair<std::size_t, Pose>> read_node_path(const fs::path& csv) {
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
std::pair<double, double> path_difference(const std::vector<std::pair<std::size_t, Pose>>& node, const fs::path& offline,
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

fs::path simulate(const test::TempDir& tmp) {
  // The tiny drive (566 scans), motion-compensated so that neither side de-skews.
  const fs::path sim = tmp / "sim";
  const auto r = test::run_command(test::app_path("segmap-simulate") + " --quiet --config " + kSimConfig +
                                   " --set sensor.azimuth_steps=1000 --set sensor.motion_distortion=false --out " +
                                   sim.string() + " --sequence 00");
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  return sim;
}

void localize_offline(const fs::path& sim, const fs::path& out, const std::string& extra) {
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

struct RosSessionListener : Catch::TestEventListenerBase {
  using TestEventListenerBase::TestEventListenerBase;
  void testRunEnded(const Catch::TestRunStats&) override { RosSession::get().shutdown(); }
};


}  // namespace

CATCH_REGISTER_LISTENER(RosSessionListener)

// Test names: no ';' (it would split ctest's list of discovered names) and no quote.
TEST_CASE("segmap_node refuses bad parameters with one ROS_FATAL line and a non-zero exit, takes the printed config "
          "of segmap-localize, and starts from its launch file", "[ros]") {
  test::TempDir tmp("segmap-ros-bad");
  RosSession::get();  // the master, and its environment for the children

  const auto refused = [&](const std::vector<std::string>& params, const std::string& expect, const std::string& tag) {
    Child node(node_argv("segmap_node_" + tag, params), tmp / (tag + ".log"));
    const std::optional<int> code = node.wait(std::chrono::seconds(30));
    const std::string log = node.log();
    INFO(tag << ":\n" << log);
    REQUIRE(code.has_value());
    CHECK(*code != 0);
    const auto fatal = fatal_lines(log);
    REQUIRE(fatal.size() == 1);
    CHECK(fatal[0].find(expect) != std::string::npos);
  };
  refused({"_config:=" + (tmp / "missing.yaml").string()}, "missing.yaml': no such file", "missing_config");
  refused({}, "~config is required", "no_config");
  test::write_text(tmp / "unknown.yaml", "mode: online\nlocalizer:\n  knn: 64\n  kn: 3\n");
  refused({"_config:=" + (tmp / "unknown.yaml").string()}, "unknown.yaml: line 4", "unknown_key");
  refused({"_config:=" + kLocalizeConfig, "_odometry:=wheels"}, "~odometry 'wheels' is unknown", "odometry_mode");
  test::write_text(tmp / "model.pt", "not a TorchScript model\n");
  refused({"_config:=" + kLocalizeConfig, "_model:=" + (tmp / "model.pt").string()}, "model.pt", "bad_model");

  // segmap-localize's whole configuration, as it prints it, is the node's: the two config structs list the
  // same keys with the same types and ranges.
  const auto printed = test::run_command(test::app_path("segmap-localize") + " --config " + kLocalizeConfig +
                                         " --print-config");
  REQUIRE(printed.exit_code == 0);
  test::write_text(tmp / "printed.yaml", printed.output);
  Child node(node_argv("segmap_node_printed", {"_config:=" + (tmp / "printed.yaml").string(), "_cloud_topic:=/points_printed"}),
             tmp / "printed.log");
  const auto end = Clock::now() + std::chrono::seconds(60);
  while (node.running() && node.log().find("segmap_node: ready") == std::string::npos && Clock::now() < end)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  INFO(node.log());
  REQUIRE(node.log().find("segmap_node: ready") != std::string::npos);
  node.signal(SIGINT);
  const auto code = node.wait(std::chrono::seconds(10));
  REQUIRE(code.has_value());
  CHECK(*code == 0);
  CHECK(fatal_lines(node.log()).empty());

  // launch/segmap.launch through the package CMake writes (<build>/ros/segmap_ros): the node with its parameters,
  // and with a bag, rosbag play with its clock. roslaunch uses the master running at ROS_MASTER_URI.
  const std::string pkg_path = std::string(SEGMAP_BINARY_DIR) + "/ros";
  const char* old_path = std::getenv("ROS_PACKAGE_PATH");
  ::setenv("ROS_PACKAGE_PATH", (pkg_path + (old_path && *old_path ? ":" + std::string(old_path) : "")).c_str(), 1);
  const auto args = test::run_command("/usr/bin/roslaunch segmap_ros segmap.launch bag:=" + (tmp / "drive.bag").string() +
                                      " --args /segmap_bag_player");
  INFO(args.output);
  CHECK(args.exit_code == 0);
  CHECK(args.output.find("play --clock --delay 3 --rate 1.0 " + (tmp / "drive.bag").string()) != std::string::npos);
  Child launch({"/usr/bin/roslaunch", "segmap_ros", "segmap.launch", "config:=" + kLocalizeConfig,
                "map_file:=" + (tmp / "launch.map").string(), "set:=localizer.knn=32 map.duplicate_distance_m=1.5"},
               tmp / "roslaunch.log");
  const auto lend = Clock::now() + std::chrono::seconds(60);
  while (launch.running() && launch.log().find("segmap_node: ready") == std::string::npos && Clock::now() < lend)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  {
    INFO(launch.log());
    REQUIRE(launch.log().find("segmap_node: ready") != std::string::npos);
  }
  launch.signal(SIGINT);
  const auto lcode = launch.wait(std::chrono::seconds(20));
  INFO(launch.log());
  REQUIRE(lcode.has_value());
  CHECK(*lcode == 0);
  CHECK(launch.log().find("segmap_node: signal received: finishing") != std::string::npos);
  CHECK(fatal_lines(launch.log()).empty());
}

TEST_CASE("segmap_node on a simulated drive played live gives the trajectory and closures of segmap-localize online, "
          "saves a map that map-query loads, and exits 0 on SIGINT", "[ros]") {
  test::TempDir tmp("segmap-ros-node");
  const fs::path sim = simulate(tmp);
  // The eigenvalue descriptor; $SEGMAP_ROS_TEST_MODEL (a model.pt of segmap-train) runs both sides with the CNN.
  const char* model_env = std::getenv("SEGMAP_ROS_TEST_MODEL");
  const std::string model = model_env ? model_env : "";
  // The offline reference: the simulator's drifting odometry (derived from the ground truth) from its file.
  const fs::path offline = tmp / "offline";
  localize_offline(sim, offline,
                   "--odometry " + (sim / "odometry/00.txt").string() + (model.empty() ? "" : " --model " + model));
  const io::KittiSequence gt = io::KittiSequence::open(sim, "00");
  io::KittiReaderConfig rc;
  rc.poses_file = (sim / "odometry/00.txt").string();
  const io::KittiSequence odo = io::KittiSequence::open(sim, "00", rc);
  const std::size_t n = gt.frames().size();
  REQUIRE(n > 100);

  RosSession::get();
  const fs::path path_csv = tmp / "node_path.csv", closures_csv = tmp / "node_closures.csv",
                 map_file = tmp / "node.map";
  // Not "segmap_node": the launch file's node (first test case) leaves its private parameters on a shared master.
  const std::string name = "segmap_node_drive";
  Child node(node_argv(name, {"_config:=" + kLocalizeConfig, "_cloud_topic:=/points", "_odometry:=topic",
                              "_odometry_topic:=/odom", "_map_file:=" + map_file.string(),
                              "_final_path_csv:=" + path_csv.string(), "_final_closures_csv:=" + closures_csv.string(),
                              "_map_publish_period:=1.0", "_model:=" + model}),
             tmp / "node.log");
  RosSession::get().init_node();
  const auto offline_closures = split(read(offline / "localizations.csv"), '\n');
  REQUIRE(offline_closures.size() >= 2);  // the header and at least one closure
  {
    ros::NodeHandle nh;
    Listener heard(nh, name, /*listen_tf=*/true);
    ros::AsyncSpinner spinner(1);
    spinner.start();
    const std::vector<ros::Time> stamps = play(nh, node, heard, gt, odo, n, PoseFeed::kOdometryTopic);

    // The last scan's map -> odom on /tf: its corrected pose (the path's last) times the inverse of its odometry.
    const bool got_tf = heard.wait(
        [&] { return heard.tf.count("map odom") && heard.tf["map odom"].header.stamp == stamps.back(); },
        std::chrono::seconds(10));
    {
      std::lock_guard<std::mutex> l(heard.m);
      REQUIRE(got_tf);
      const Pose C = *ros_node::to_pose(heard.tf["map odom"].transform);
      const Pose P = *ros_node::to_pose(heard.path.poses.back().pose);
      const Pose expect = P * odo.pose_velo(gt.frames()[n - 1]).inverse();
      CHECK((C.translation() - expect.translation()).norm() < 1e-9);
      CHECK((C.linear() - expect.linear()).norm() < 1e-9);
      CHECK(heard.path.header.frame_id == "map");
      // The closure markers: one line (two points) per closure so far, as many as offline (finish() adds none here).
      std::size_t lines = 0;
      for (const auto& m : heard.closures.markers)
        if (m.ns == "loop_closures") lines += m.points.size() / 2;
      CHECK(lines + 1 == offline_closures.size());
    }

    // ~save_map: the map file, written where ~map_file says, answered with its path.
    std_srvs::Trigger save;
    REQUIRE(ros::service::waitForService("/" + name + "/save_map", ros::Duration(10)));
    REQUIRE(ros::service::call("/" + name + "/save_map", save));
    INFO(save.response.message);
    CHECK(save.response.success);
    CHECK(save.response.message == fs::absolute(map_file).string());
    REQUIRE(fs::exists(map_file));

    // The map cloud (latched, republished on change) in the map frame.
    const bool got_map = heard.wait([&] { return heard.map_cloud_points > 0; }, std::chrono::seconds(10));
    {
      std::lock_guard<std::mutex> l(heard.m);
      CHECK(got_map);
      CHECK(heard.map_cloud_frame == "map");
    }
    // With a CNN that has a decoder, the node advertises the map decoded from its descriptors.
    if (heard.reconstruction_sub.getNumPublishers() > 0) {
      const bool got_rec = heard.wait([&] { return heard.reconstruction_points > 0; }, std::chrono::seconds(15));
      CHECK(got_rec);
      WARN("map reconstruction: " << heard.reconstruction_points << " points");
    }

    // SIGINT: finish(), the CSV files, exit 0 within a few seconds.
    interrupt(node);
    spinner.stop();
  }

  // The node's final path (after finish()) against the offline run's. The node gets the same scans (float32, bit
  // for bit), the same odometry up to the rounding of its trip through a quaternion (about 1e-16 of each rotation)
  // and times within 0.5 ns (nanosecond stamps); the rest is the same deterministic code, so the paths differ by
  // rounding carried through the pose graph (measured: 1.7e-13 m, 2.4e-15 rad). 1e-6 m and 1e-8 rad leave a margin
  // of 10^7 over that and are far below what a different closure or pose-graph solution would move (centimetres at
  // least).
  const auto node_path = read_node_path(path_csv);
  REQUIRE(node_path.size() == n);
  const auto [worst_m, worst_rad] = path_difference(node_path, offline, gt, false);
  WARN("final path against segmap-localize online: worst " << worst_m << " m, " << worst_rad << " rad over " << n
                                                            << " scans");
  CHECK(worst_m < 1e-6);
  CHECK(worst_rad < 1e-8);

  // The closures: the same scan pairs in the same order, with the same inlier counts.
  const auto node_rows = split(read(closures_csv), '\n');
  CHECK(node_rows.size() == offline_closures.size());
  CHECK(node_rows[0] == "query_frame,anchor_frame,query_stamp,anchor_stamp,inliers,x,y,z,qx,qy,qz,qw");
  for (std::size_t i = 1; i < std::min(offline_closures.size(), node_rows.size()); ++i) {
    const auto a = split(offline_closures[i], ','), b = split(node_rows[i], ',');
    INFO("closure " << i << ": offline " << offline_closures[i] << ", node " << node_rows[i]);
    REQUIRE(b.size() == 12);
    CHECK(a[0] == b[0]);
    CHECK(a[1] == b[1]);
    CHECK(a[2] == b[4]);
  }

  // The saved map loads, and segmap-localize localizes the drive's first scans against it in map-query.
  const localization::MapFile mf = localization::load_map_file(map_file);
  CHECK(mf.map.size() > 100);
  CHECK(mf.scan_poses.size() == n);
  const auto q = test::run_command(test::app_path("segmap-localize") + " --kitti " + sim.string() +
                                   " --sequence 00 --config " + kLocalizeConfig + (model.empty() ? "" : " --model " + model) +
                                   " --mode map-query --map " +
                                   map_file.string() + " --set max_scans=60 --no-plots --no-viewer --out " +
                                   (tmp / "query").string());
  INFO(q.output);
  REQUIRE(q.exit_code == 0);
  const std::string summary = read(tmp / "query/summary.yaml");
  CHECK(summary.find("map_file: " + map_file.string()) != std::string::npos);
  CHECK(summary.find("map_segments: " + std::to_string(mf.map.size())) != std::string::npos);
}

TEST_CASE("segmap_node with its odometry from tf gives the result of the odometry topic, and with the LiDAR "
          "odometry that of segmap-localize with it", "[ros]") {
  test::TempDir tmp("segmap-ros-modes");
  const fs::path sim = simulate(tmp);
  const std::size_t n = 120;  // 12 s of the drive: no closure yet (time filter 20 s), the odometry alone
  localize_offline(sim, tmp / "offline-file", "--odometry " + (sim / "odometry/00.txt").string() +
                                                  " --set max_scans=" + std::to_string(n));
  localize_offline(sim, tmp / "offline-lidar", "--odometry lidar --set max_scans=" + std::to_string(n));
  const io::KittiSequence gt = io::KittiSequence::open(sim, "00");
  io::KittiReaderConfig rc;
  rc.poses_file = (sim / "odometry/00.txt").string();
  const io::KittiSequence odo = io::KittiSequence::open(sim, "00", rc);

  RosSession::get().init_node();
  {
    ros::NodeHandle nh;
    ros::AsyncSpinner spinner(1);
    spinner.start();
    {  // tf: odom -> velodyne on /tf at each cloud's stamp.
      Child node(node_argv("segmap_node_tf", {"_config:=" + kLocalizeConfig, "_odometry:=tf",
                                              "_final_path_csv:=" + (tmp / "tf.csv").string()}),
                 tmp / "node_tf.log");
      Listener heard(nh, "segmap_node_tf", false);
      play(nh, node, heard, gt, odo, n, PoseFeed::kTf);
      interrupt(node);
      const auto [m, rad] = path_difference(read_node_path(tmp / "tf.csv"), tmp / "offline-file", gt, false);
      WARN("~odometry tf against segmap-localize: worst " << m << " m, " << rad << " rad");
      CHECK(m < 1e-6);  // as for the odometry topic (the previous test case)
      CHECK(rad < 1e-8);
    }
    {  // lidar: the clouds alone.
      Child node(node_argv("segmap_node_lidar", {"_config:=" + kLocalizeConfig, "_odometry:=lidar",
                                                 "_final_path_csv:=" + (tmp / "lidar.csv").string()}),
                 tmp / "node_lidar.log");
      Listener heard(nh, "segmap_node_lidar", true);
      const std::vector<ros::Time> stamps = play(nh, node, heard, gt, odo, n, PoseFeed::kNone);
      const bool got = heard.wait([&] { return heard.tf.count("odom velodyne") &&
                                               heard.tf["odom velodyne"].header.stamp == stamps.back(); },
                                  std::chrono::seconds(10));
      CHECK(got);
      interrupt(node);
      // segmap-localize --odometry lidar starts the front end at the first ground-truth pose, the node at the
      // identity; a KITTI-convention drive's first velodyne pose is the identity up to the rounding of Tr^-1 Tr,
      // so both register the same scans from the same start: the tolerance of the odometry topic (measured:
      // 1.3e-13 m, 2.1e-15 rad), relative to the first pose so that the start's rounding does not count.
      const auto [m, rad] = path_difference(read_node_path(tmp / "lidar.csv"), tmp / "offline-lidar", gt, true);
      WARN("~odometry lidar against segmap-localize --odometry lidar (relative to the first pose): worst " << m << " m, "
                                                                                                      << rad << " rad");
      CHECK(m < 1e-6);
      CHECK(rad < 1e-8);
    }
    spinner.stop();
  }
}

TEST_CASE("segmap_node drops clouds when its queue is full, counted and warned, without blocking the callback",
          "[ros]") {
  test::TempDir tmp("segmap-ros-drops");
  const fs::path sim = simulate(tmp);
  const io::KittiSequence gt = io::KittiSequence::open(sim, "00");
  RosSession::get().init_node();
  {
    ros::NodeHandle nh;
    ros::AsyncSpinner spinner(1);
    spinner.start();
    Child node(node_argv("segmap_node_drops", {"_config:=" + kLocalizeConfig, "_odometry:=lidar", "_queue_size:=1"}),
               tmp / "node.log");
    Listener heard(nh, "segmap_node_drops", false);
    ros::Publisher clouds = nh.advertise<sensor_msgs::PointCloud2>("/points", 100);
    const auto end = Clock::now() + std::chrono::seconds(60);
    while ((clouds.getNumSubscribers() == 0 || heard.path_sub.getNumPublishers() == 0) && node.running() &&
           Clock::now() < end)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    REQUIRE(clouds.getNumSubscribers() > 0);
    // 40 scans at 100 Hz, 4x faster than the worker takes them.
    ros::WallRate rate(100.0);
    for (std::size_t i = 0; i < 40; ++i) {
      sensor_msgs::PointCloud2 c = ros_node::to_cloud_msg(gt.read_scan(gt.frames()[i], false).points, "velodyne");
      c.header.stamp = ros::Time(1.0e9) + ros::Duration(gt.time(gt.frames()[i]));
      clouds.publish(c);
      rate.sleep();
    }
    std::this_thread::sleep_for(std::chrono::seconds(1));
    interrupt(node);
    const std::string log = node.log();
    INFO(log);
    CHECK(log.find("clouds so far: the worker is behind (queue of 1 full)") != std::string::npos);
    std::smatch m;
    REQUIRE(std::regex_search(log, m, std::regex("clouds received ([0-9]+), scans processed ([0-9]+), dropped \\(queue full\\) "
                                                 "([0-9]+), without a pose ([0-9]+), out of order ([0-9]+), refused clouds ([0-9]+)")));
    const long received = std::stol(m[1]), processed = std::stol(m[2]), dropped = std::stol(m[3]);
    WARN("40 clouds at 100 Hz, queue of 1: " << received << " received, " << processed << " processed, " << dropped
                                             << " dropped");
    CHECK(received > 30);  // roscpp's own queue (queue_size + 2) may have dropped a few before the callback
    CHECK(dropped > 0);
    CHECK(processed > 0);
    CHECK(processed + dropped + std::stol(m[4]) + std::stol(m[5]) + std::stol(m[6]) == received);
    spinner.stop();
  }
}

TEST_CASE("segmap_node queue and pose buffer", "[ros]") {
  ros_node::BoundedQueue<int> q(2);
  CHECK(q.push(1));
  CHECK(q.push(2));
  CHECK_FALSE(q.push(3));  // full: refused at once, never blocks
  int v = 0;
  REQUIRE(q.pop(v));
  CHECK(v == 1);
  q.close();
  CHECK_FALSE(q.push(4));
  REQUIRE(q.pop(v));  // what was queued before close() is still taken
  CHECK(v == 2);
  CHECK_FALSE(q.pop(v));

  ros_node::StampedPoseBuffer b(3);
  Pose a = Pose::Identity(), c = Pose::Identity();
  c.translation() = Eigen::Vector3d(2, 0, 0);
  c.linear() = Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  CHECK(b.push(100, a));
  CHECK(b.push(200, c));
  CHECK_FALSE(b.push(200, c));  // stamps must increase
  REQUIRE(b.pose_at(200));
  CHECK(b.pose_at(200)->matrix() == c.matrix());  // exact stamp: the pose as given, bit for bit
  const auto mid = b.pose_at(150);
  REQUIRE(mid);
  CHECK((mid->translation() - Eigen::Vector3d(1, 0, 0)).norm() < 1e-12);
  CHECK(std::abs(Eigen::AngleAxisd(mid->linear()).angle() - 0.2) < 1e-12);
  CHECK_FALSE(b.pose_at(99));
  CHECK_FALSE(b.pose_at(201));
  const auto t0 = Clock::now();
  CHECK_FALSE(b.wait_for(300, std::chrono::milliseconds(50)));  // nothing newer arrives: nullopt at the timeout
  CHECK(Clock::now() - t0 >= std::chrono::milliseconds(45));
  std::thread later([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    b.push(400, c);
  });
  const auto w = b.wait_for(300, std::chrono::seconds(5));  // woken by the push, interpolated
  later.join();
  REQUIRE(w);
  CHECK((w->translation() - c.translation()).norm() < 1e-12);
  CHECK(b.push(500, a));
  CHECK(b.size() == 3);  // capacity: the oldest left
  CHECK_FALSE(b.pose_at(100));

  // Per-point times as revolution fractions; non-finite returns dropped with their times.
  CHECK(ros_node::revolution_fractions({0.05f, 0.0f, 0.1f}) == std::vector<float>{0.5f, 0.0f, 1.0f});
  PointCloud pts{{1, 2, 3, 0}, {NAN, 0, 0, 0}, {4, 5, 6, 1}};
  std::vector<float> times{0.0f, 0.5f, 1.0f};
  CHECK(ros_node::drop_nonfinite(pts, times) == 1);
  REQUIRE(pts.size() == 2);
  CHECK(pts[1].x == 4);
  CHECK(times == std::vector<float>{0.0f, 1.0f});
}
