// segmap_node live on loopback (docs/ros.md, "What the test checks"): a simulated drive played to the node
// through roscpp by the test itself, one scan at a time, against segmap-localize --mode online on the same
// drive and config; ~save_map, SIGINT, and bad parameters. Everything on 127.0.0.1: a rosmaster of our own on a
// free port, ROS_IP / ROS_HOSTNAME 127.0.0.1, ROS_HOME and ROS_LOG_DIR in the test's temporary folder.

#include "ros_test_machinery.hpp"

using namespace segmap_ros_test;

namespace {

struct RosSessionListener : Catch::TestEventListenerBase {
  using TestEventListenerBase::TestEventListenerBase;
  void testRunEnded(const Catch::TestRunStats&) override { RosSession::get().shutdown(); }
};


}  // namespace

CATCH_REGISTER_LISTENER(RosSessionListener)

// Test names: no ';' (it would split ctest's list of discovered names) and no quote.
TEST_CASE("segmap_node refuses bad parameters with one ROS_FATAL line and a non-zero exit, takes the printed config "
          "of segmap-localize, and starts from its launch file", "[ros][e2e]") {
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
          "saves a map that map-query loads, and exits 0 on SIGINT", "[ros][e2e]") {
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
  // rounding carried through the pose graph. 1e-6 m and 1e-8 rad leave a wide margin over that and are far
  // below what a different closure or pose-graph solution would move (centimetres at least).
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
          "odometry that of segmap-localize with it", "[ros][e2e]") {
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
      // so both register the same scans from the same start: the tolerance of the odometry topic,
      // relative to the first pose so that the start's rounding does not count.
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
          "[ros][e2e]") {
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
    // 40 scans at 100 Hz, faster than the worker takes them.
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
