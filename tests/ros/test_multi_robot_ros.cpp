// Robots on separate machines over ROS (docs/ros.md, "Robots on separate machines"): two segmap_node instances
// (robot 1 and robot 2, publish_segments on) and one segmap_map_node on loopback. The tiny simulated drive is split
// in two as segmap-localize --robots 2 splits it, robot 2's odometry frame is offset by a known rigid transform, and
// the map node must link the robots with that transform; its bandwidth report is checked against the message layout
// and compared with segmap-localize --robots 2 --mode online's figure. Also the segment and constraint cloud
// layouts without ROS.

#include <cmath>
#include <regex>

#include "ros_test_machinery.hpp"
#include "segment_messages.hpp"
#include <std_msgs/String.h>

using namespace segmap_ros_test;
using segmap::ros_node::ConstraintRecord;
using segmap::ros_node::SegmentRecord;

namespace {

io::PointCloud2View view_of(const io::EncodedPointCloud2& e, std::size_t n) {
  io::PointCloud2View v;
  v.width = static_cast<std::uint32_t>(n);
  v.point_step = e.point_step;
  v.row_step = e.point_step * v.width;
  v.fields = e.fields;
  v.data = e.data.data();
  v.data_size = e.data.size();
  return v;
}

Pose make_pose(double yaw_deg, const Eigen::Vector3d& t, double roll_deg = 0) {
  Pose P = Pose::Identity();
  P.linear() = (Eigen::AngleAxisd(yaw_deg * M_PI / 180, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(roll_deg * M_PI / 180, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  P.translation() = t;
  return P;
}

double rot_deg(const Pose& P) { return Eigen::AngleAxisd(P.linear()).angle() * 180.0 / M_PI; }

/// A number after `key: ` in `text` (the first occurrence after `from`), NaN when absent.
double number_after(const std::string& text, const std::string& key, std::size_t from = 0) {
  const auto at = text.find(key + ": ", from);
  if (at == std::string::npos) return std::nan("");
  return std::strtod(text.c_str() + at + key.size() + 2, nullptr);
}

/// "[a, b, c, ...]" after `key: ` as a pose (tx ty tz qx qy qz qw).
std::optional<Pose> pose_after(const std::string& text, const std::string& key, std::size_t from = 0) {
  const auto at = text.find(key + ": [", from);
  if (at == std::string::npos) return std::nullopt;
  double v[7];
  const char* c = text.c_str() + at + key.size() + 3;
  for (double& x : v) {
    char* end = nullptr;
    x = std::strtod(c, &end);
    c = end + 1;
  }
  Pose P = Pose::Identity();
  P.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
  P.linear() = Eigen::Quaterniond(v[6], v[3], v[4], v[5]).normalized().toRotationMatrix();
  return P;
}

/// Serialized size of a PointCloud2 without its data bytes (what every message costs beyond its points).
std::size_t cloud_overhead(const std::vector<io::PointField2>& fields, const std::string& frame_id) {
  std::size_t n = 4 + 8 + 4 + frame_id.size();  // header: seq, stamp, frame_id
  n += 4 + 4;                                    // height, width
  n += 4;                                        // fields[] length
  for (const auto& f : fields) n += 4 + f.name.size() + 4 + 1 + 4;
  n += 1 + 4 + 4 + 4 + 1;  // is_bigendian, point_step, row_step, data length, is_dense
  return n;
}

}  // namespace

TEST_CASE("segment and constraint clouds round-trip and refuse other layouts", "[ros]") {
  std::vector<SegmentRecord> segs(3);
  for (int i = 0; i < 3; ++i) {
    SegmentRecord& s = segs[i];
    s.centroid = Eigen::Vector3f(1.5f * i, -2.25f, 0.125f);
    s.id = (std::uint64_t{7} << 32) | (100 + i);
    s.frame = 40 + i;
    s.time = 12.3456789 + i;
    s.T_odom_sensor = make_pose(20.0 * i, {100.0 + i, -50.0, 1.0}, 2.0);
    s.robot = 2;
    s.semantic_class = static_cast<std::int16_t>(i - 1);
    s.descriptor = Eigen::VectorXf::LinSpaced(5, float(i), float(i) + 1.0f);
  }
  const io::EncodedPointCloud2 enc = ros_node::encode_segment_cloud(segs, 5);
  CHECK(enc.point_step == 64 + 4 * 5);
  CHECK(enc.data.size() == 3 * enc.point_step);
  const auto back = ros_node::decode_segment_cloud(view_of(enc, 3), "test");
  REQUIRE(back.size() == 3);
  for (int i = 0; i < 3; ++i) {
    CHECK(back[i].centroid == segs[i].centroid);
    CHECK(back[i].id == segs[i].id);
    CHECK(back[i].frame == segs[i].frame);
    CHECK(back[i].time == segs[i].time);
    CHECK(back[i].robot == 2);
    CHECK(back[i].semantic_class == segs[i].semantic_class);
    CHECK(back[i].descriptor == segs[i].descriptor);
    // The pose travels as float32: about 1e-5 m at 100 m, 1e-7 in rotation.
    CHECK((back[i].T_odom_sensor.translation() - segs[i].T_odom_sensor.translation()).norm() < 2e-5);
    CHECK(rot_deg(Pose(back[i].T_odom_sensor.inverse() * segs[i].T_odom_sensor)) < 1e-4);
  }
  CHECK(ros_node::segment_cloud_dim(view_of(enc, 3), "test") == 5);
  // Another layout: a truncated cloud, a missing field, a moved field, a non-finite descriptor.
  io::PointCloud2View v = view_of(enc, 3);
  v.data_size -= 1;
  CHECK_THROWS_WITH(ros_node::decode_segment_cloud(v, "here"), Catch::Contains("here") && Catch::Contains("bytes"));
  v = view_of(enc, 3);
  v.fields.erase(v.fields.begin() + 3);
  CHECK_THROWS_WITH(ros_node::decode_segment_cloud(v, "here"), Catch::Contains("no field 'id_hi'"));
  v = view_of(enc, 3);
  v.fields[5].offset = 24;
  CHECK_THROWS_WITH(ros_node::decode_segment_cloud(v, "here"), Catch::Contains("field 'frame'"));
  io::PointCloud2View xyz;
  xyz.fields = {{"x", 0, 7, 1}, {"y", 4, 7, 1}, {"z", 8, 7, 1}};
  CHECK_THROWS_WITH(ros_node::decode_segment_cloud(xyz, "here"), Catch::Contains("no field 'descriptor'"));
  segs[1].descriptor[2] = std::nanf("");
  const io::EncodedPointCloud2 bad = ros_node::encode_segment_cloud(segs, 5);
  CHECK_THROWS_WITH(ros_node::decode_segment_cloud(view_of(bad, 3), "here"), Catch::Contains("segment 1"));
  CHECK_THROWS(ros_node::encode_segment_cloud(segs, 6));  // descriptor of another dimension
  CHECK(ros_node::decode_segment_cloud(view_of(ros_node::encode_segment_cloud({}, 5), 0), "empty").empty());

  ConstraintRecord c;
  c.robot_a = 1, c.robot_b = 2, c.frame_a = 70, c.frame_b = 530, c.inliers = 17;
  c.T_frames = make_pose(-35.0, {12.0, 80.0, -3.0});
  c.T_ab = make_pose(170.0, {0.5, -0.25, 0.0}, 1.0);
  const io::EncodedPointCloud2 ce = ros_node::encode_constraint_cloud({c});
  CHECK(ce.point_step == 128);
  const auto cb = ros_node::decode_constraint_cloud(view_of(ce, 1), "test");
  REQUIRE(cb.size() == 1);
  CHECK(cb[0].robot_a == 1);
  CHECK(cb[0].robot_b == 2);
  CHECK(cb[0].frame_a == 70);
  CHECK(cb[0].frame_b == 530);
  CHECK(cb[0].inliers == 17);
  CHECK((cb[0].T_frames.matrix() - c.T_frames.matrix()).norm() < 1e-12);
  CHECK((cb[0].T_ab.matrix() - c.T_ab.matrix()).norm() < 1e-12);
}

TEST_CASE("two segmap_node robots and segmap_map_node on loopback link the robots with their odometry frames' "
          "offset and report the segment bandwidth",
          "[ros][multi_robot][e2e]") {
  const auto t_start = Clock::now();
  test::TempDir tmp("segmap-ros-multi");
  const fs::path sim = simulate(tmp);
  const io::KittiSequence gt = io::KittiSequence::open(sim, "00");
  const std::size_t n = gt.frames().size();
  const std::size_t per = n / 2;  // segmap-localize --robots 2: robot r drives frames [r per, (r + 1) per)

  // Robot 2's odometry frame: offset by D (its poses are D * the true pose), so that the frames differ by a
  // rotation of 35 degrees and 130 m. Both robots drive with the ground-truth poses in their frames: the frame
  // transform is then exactly D^-1, and what the map node estimates differs from it only by its own error.
  const Pose D = make_pose(35.0, {120.0, -45.0, 3.0});

  RosSession::get().init_node();
  ros::NodeHandle nh;
  ros::AsyncSpinner spinner(2);
  spinner.start();

  const auto robot_argv = [&](int k) {
    const std::string r = "robot" + std::to_string(k);
    return std::vector<std::string>{test::app_path("segmap_node"), "__name:=segmap_node", "__ns:=" + r,
                                    "_config:=" + kLocalizeConfig, "_cloud_topic:=/" + r + "/points",
                                    "_odometry_topic:=/" + r + "/odom", "_odom_frame:=" + r + "/odom",
                                    "_map_frame:=" + r + "/map", "_publish_segments:=true",
                                    "_robot_id:=" + std::to_string(k)};
  };
  const fs::path report = tmp / "map_node_report.yaml";
  Child map_node({test::app_path("segmap_map_node"), "__name:=segmap_map_node_mr", "_config:=" + kLocalizeConfig,
                  "_robots:=/robot1/segmap_node/segments_out /robot2/segmap_node/segments_out", "_reference_robot:=1",
                  "_report_yaml:=" + report.string()},
                 tmp / "map_node.log");
  Child robot1(robot_argv(1), tmp / "robot1.log");
  Child robot2(robot_argv(2), tmp / "robot2.log");
  Listener heard1(nh, "robot1/segmap_node", /*listen_tf=*/true);
  Listener heard2(nh, "robot2/segmap_node", false);
  std::mutex cm;
  std::vector<ConstraintRecord> constraints;
  ros::Subscriber csub = nh.subscribe<sensor_msgs::PointCloud2>(
      "/segmap_map_node_mr/constraints", 100,
      boost::function<void(const sensor_msgs::PointCloud2ConstPtr&)>([&](const sensor_msgs::PointCloud2ConstPtr& m) {
        const auto cs = ros_node::decode_constraint_cloud(ros_node::view_of(*m), "constraints");
        std::lock_guard<std::mutex> l(cm);
        constraints.insert(constraints.end(), cs.begin(), cs.end());
      }));

  // The test hears the segment clouds too: the map node's counts must be what was sent.
  std::size_t sent_msgs[2] = {0, 0}, sent_bytes[2] = {0, 0}, sent_segments[2] = {0, 0};
  std::vector<ros::Subscriber> ssubs;
  for (int k = 0; k < 2; ++k)
    ssubs.push_back(nh.subscribe<sensor_msgs::PointCloud2>(
        "/robot" + std::to_string(k + 1) + "/segmap_node/segments_out", 1000,
        boost::function<void(const sensor_msgs::PointCloud2ConstPtr&)>([&, k](const sensor_msgs::PointCloud2ConstPtr& m) {
          std::lock_guard<std::mutex> l(cm);
          ++sent_msgs[k];
          sent_bytes[k] += ros::serialization::serializationLength(*m);
          sent_segments[k] += m->width;
        })));

  // The player: both robots at once, scan by scan (robot 1 frame i, robot 2 frame per + i), each stamped
  // 1e9 s + the drive's time; the next step once both paths hold this one.
  std::vector<ros::Publisher> clouds, odoms;
  for (int k = 1; k <= 2; ++k) {
    clouds.push_back(nh.advertise<sensor_msgs::PointCloud2>("/robot" + std::to_string(k) + "/points", 4));
    odoms.push_back(nh.advertise<nav_msgs::Odometry>("/robot" + std::to_string(k) + "/odom", 50));
  }
  {
    const auto end = Clock::now() + std::chrono::seconds(60);
    const auto ready = [&] {
      for (int k = 0; k < 2; ++k)
        if (clouds[k].getNumSubscribers() == 0 || odoms[k].getNumSubscribers() == 0) return false;
      // Every segment cloud must reach the map node: wait until each robot logged its connection.
      for (Child* robot : {&robot1, &robot2})
        if (robot->log().find("subscriber /segmap_map_node_mr connected") == std::string::npos) return false;
      return heard1.path_sub.getNumPublishers() > 0 && heard2.path_sub.getNumPublishers() > 0 &&
             ssubs[0].getNumPublishers() > 0 && ssubs[1].getNumPublishers() > 0 &&
             map_node.log().find("segmap_map_node: ready") != std::string::npos;
    };
    while (!ready() && robot1.running() && robot2.running() && map_node.running() && Clock::now() < end)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    INFO(robot1.log() << "\n" << robot2.log() << "\n" << map_node.log());
    REQUIRE(ready());
  }
  const auto play0 = Clock::now();
  ros::WallRate rate(50.0);
  for (std::size_t i = 0; i < per; ++i) {
    for (int k = 0; k < 2; ++k) {
      const std::size_t f = gt.frames()[k * per + i];
      const ros::Time stamp = ros::Time(1.0e9) + ros::Duration(gt.time(f));
      const std::string r = "robot" + std::to_string(k + 1);
      nav_msgs::Odometry o;
      o.header.stamp = stamp;
      o.header.frame_id = r + "/odom";
      o.child_frame_id = r + "/velodyne";
      o.pose.pose = ros_node::to_pose_msg(k == 0 ? gt.pose_velo(f) : Pose(D * gt.pose_velo(f)));
      odoms[k].publish(o);
      const io::Scan scan = gt.read_scan(f, false);
      sensor_msgs::PointCloud2 c = ros_node::to_cloud_msg(scan.points, r + "/velodyne");
      c.header.stamp = stamp;
      clouds[k].publish(c);
    }
    const bool got = heard1.wait([&] { return heard1.path_size >= i + 1 || !robot1.running(); }, std::chrono::seconds(30)) &&
                     heard2.wait([&] { return heard2.path_size >= i + 1 || !robot2.running(); }, std::chrono::seconds(30));
    INFO("step " << i << "\n" << robot1.log() << "\n" << robot2.log());
    REQUIRE(got);
    rate.sleep();
  }
  WARN("played 2 x " << per << " scans in " << std::chrono::duration<double>(Clock::now() - play0).count() << " s");
  // The map node may be behind (a query is a clique search): wait until its ~report counts every segment cloud
  // the robots sent (as the test heard them), then stop it.
  std::mutex rm;
  std::string live_report;
  ros::Subscriber rsub = nh.subscribe<std_msgs::String>(
      "/segmap_map_node_mr/report", 2, boost::function<void(const std_msgs::StringConstPtr&)>([&](const std_msgs::StringConstPtr& m) {
        std::lock_guard<std::mutex> l(rm);
        live_report = m->data;
      }));
  const auto caught_up = [&] {
    std::lock_guard<std::mutex> l(rm), l2(cm);
    for (int k = 1; k <= 2; ++k) {
      const auto r_at = live_report.find("{robot: " + std::to_string(k) + ",");
      if (r_at == std::string::npos || number_after(live_report, "messages", r_at) != double(sent_msgs[k - 1])) return false;
    }
    return true;
  };
  const auto wait0 = Clock::now();
  while (!caught_up() && map_node.running() && Clock::now() - wait0 < std::chrono::seconds(60))
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  WARN("the map node caught up " << std::chrono::duration<double>(Clock::now() - wait0).count() << " s after the play");
  CHECK(caught_up());
  interrupt(robot1);
  interrupt(robot2);
  for (Child* robot : {&robot1, &robot2}) {
    const auto lines = split(robot->log(), '\n');
    for (const auto& l : lines)
      if (l.find("segments published") != std::string::npos) WARN(l);
  }
  map_node.signal(SIGINT);
  const auto code = map_node.wait(std::chrono::seconds(10));
  const std::string log = map_node.log();
  INFO(log);
  REQUIRE(code.has_value());
  CHECK(*code == 0);
  CHECK(fatal_lines(log).empty());
  REQUIRE(fs::exists(report));
  const std::string rep = read(report);
  INFO(rep);
  WARN("segmap_map_node report:\n" << rep);

  // Linked, and the estimated transform robot1/odom -> robot2/odom (tf parent robot1/odom, child robot2/odom:
  // maps robot 2's coordinates onto robot 1's) is D^-1. Tolerance 0.5 m and 1 degree: with exact poses, the
  // estimate's error is that of the segment centroids (a segment is seen from other places by the two robots and
  // grows differently: decimetres each), averaged over every accepted constraint, each a least-squares fit of 10
  // or more centroid pairs across tens of metres. A wrong association is off by metres (docs/localization.md,
  // "Multi-robot").
  CHECK(rep.find("linked: true") != std::string::npos);
  const auto at = rep.find("child: \"robot2/odom\"");
  REQUIRE(at != std::string::npos);
  CHECK(rep.find("parent: \"robot1/odom\"") != std::string::npos);
  const std::optional<Pose> T = pose_after(rep, "T", at);
  REQUIRE(T);
  const Pose err = *T * D;  // identity when T = D^-1
  WARN("estimated robot1/odom -> robot2/odom off the known offset by " << err.translation().norm() << " m, "
       << rot_deg(err) << " deg");
  CHECK(err.translation().norm() < 0.5);
  CHECK(rot_deg(err) < 1.0);
  {
    std::lock_guard<std::mutex> l(heard1.m);
    const auto it = heard1.tf.find("robot1/odom robot2/odom");
    REQUIRE(it != heard1.tf.end());
    const auto Ttf = ros_node::to_pose(it->second.transform);
    REQUIRE(Ttf);
    CHECK((Ttf->translation() - T->translation()).norm() < 1e-3);
  }
  const double n_constraints = number_after(rep, "constraints");
  CHECK(n_constraints >= 2);  // multi_robot.confirmations: 2 agreeing associations link the pair
  {
    std::lock_guard<std::mutex> l(cm);
    CHECK(double(constraints.size()) == n_constraints);
    for (const auto& c : constraints) {
      CHECK(c.robot_a == 1);
      CHECK(c.robot_b == 2);
      CHECK(c.inliers >= 7);
    }
  }

  // Bandwidth: per robot, bytes = messages x (the PointCloud2's serialized size without data) + segments x the
  // layout's point_step, exactly (ros::serialization of the message the node sent).
  const int dim = static_cast<int>(number_after(rep, "dim"));
  REQUIRE(dim > 0);
  const std::size_t step = ros_node::segment_point_step(dim);
  double topic_kBps = 0;
  std::size_t topic_segments = 0;
  for (int k = 1; k <= 2; ++k) {
    const auto r_at = rep.find("{robot: " + std::to_string(k) + ",");
    REQUIRE(r_at != std::string::npos);
    const double bytes = number_after(rep, "bytes", r_at), msgs = number_after(rep, "messages", r_at);
    const double segsn = number_after(rep, "segments", r_at), kBps = number_after(rep, "kB_per_s", r_at);
    const double span = number_after(rep, "span_s", r_at);
    INFO("robot " << k);
    CHECK(std::isfinite(kBps));
    CHECK(kBps > 0);
    CHECK(bytes > 0);
    CHECK(msgs > 0);
    CHECK(segsn >= msgs);  // a message is sent only when the scan added segments
    CHECK(number_after(rep, "refused", r_at) == 0);
    {
      std::lock_guard<std::mutex> l(cm);  // what the robot sent, as the test heard it
      CHECK(msgs == double(sent_msgs[k - 1]));
      CHECK(bytes == double(sent_bytes[k - 1]));
      CHECK(segsn == double(sent_segments[k - 1]));
    }
    const std::size_t overhead = cloud_overhead(ros_node::segment_cloud_fields(dim), "robot" + std::to_string(k) + "/odom");
    CHECK(bytes == msgs * double(overhead) + segsn * double(step));
    CHECK(bytes / segsn >= double(step));
    CHECK(bytes / segsn <= double(step + overhead));
    CHECK(std::abs(kBps - bytes / 1000.0 / span) < 1e-3 * kBps + 1e-4);
    topic_kBps += kBps;
    topic_segments += static_cast<std::size_t>(segsn);
  }

  // segmap-localize --robots 2 --mode online on the same drive (its own odometry file and split): its
  // bandwidth_kB_per_s.map_segments counts the same completed segments at 4 D + 36 bytes; the topics carry
  // 64 + 4 D per segment plus a message header. Expected topic / offline ratio: (bytes per segment on the topic) /
  // (4 D + 36) x (segments on the topics / segments offline); the segment counts differ a little (drifting
  // odometry offline, exact poses here; the tracks still open at the end are not sent), so the test asserts the
  // ratio within a factor 1.5 of the layout's ratio, and the segment counts within a factor 1.5 of each other.
  const fs::path off = tmp / "offline_r2";
  const auto r = test::run_command(test::app_path("segmap-localize") + " --kitti " + sim.string() +
                                   " --sequence 00 --config " + kLocalizeConfig +
                                   " --mode online --robots 2 --no-plots --no-viewer --out " + off.string());
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  const std::string summary = read(off / "summary.yaml");
  const double off_map_kBps = number_after(summary, "map_segments", summary.find("bandwidth_kB_per_s"));
  const double off_desc_kBps = number_after(summary, "descriptors", summary.find("bandwidth_kB_per_s"));
  const double off_inserted = number_after(summary, "map_segments_inserted");
  const double per_desc = number_after(summary, "bytes_per_descriptor");
  REQUIRE(std::isfinite(off_map_kBps));
  REQUIRE(off_inserted > 0);
  CHECK(per_desc == 4.0 * dim + 36.0);
  const double topic_total_bytes_per_seg =
      (number_after(rep, "bytes", rep.find("{robot: 1,")) + number_after(rep, "bytes", rep.find("{robot: 2,"))) /
      double(topic_segments);
  const double expected = topic_total_bytes_per_seg / per_desc * (double(topic_segments) / off_inserted);
  const double ratio = topic_kBps / off_map_kBps;
  WARN("bandwidth: topics " << topic_kBps << " kB/s (" << topic_segments << " segments, "
       << topic_total_bytes_per_seg << " bytes each); segmap-localize --robots 2 --mode online: map segments "
       << off_map_kBps << " kB/s (" << off_inserted << " segments at " << per_desc << " bytes), all descriptors "
       << off_desc_kBps << " kB/s; ratio " << ratio << ", expected from the layout " << expected);
  CHECK(double(topic_segments) / off_inserted > 1 / 1.5);
  CHECK(double(topic_segments) / off_inserted < 1.5);
  CHECK(ratio > expected / 1.5);
  CHECK(ratio < expected * 1.5);
  WARN("multi-robot ROS test: " << std::chrono::duration<double>(Clock::now() - t_start).count() << " s");
}

TEST_CASE("segmap_map_node refuses bad parameters and segment clouds of another descriptor dimension",
          "[ros][multi_robot][e2e]") {
  test::TempDir tmp("segmap-ros-map-bad");
  RosSession::get().init_node();
  const std::string map_node = test::app_path("segmap_map_node");
  {
    Child node({map_node, "__name:=segmap_map_node_norobots", "_config:=" + kLocalizeConfig}, tmp / "norobots.log");
    const auto code = node.wait(std::chrono::seconds(30));
    INFO(node.log());
    REQUIRE(code.has_value());
    CHECK(*code != 0);
    const auto fatal = fatal_lines(node.log());
    REQUIRE(fatal.size() == 1);
    CHECK(fatal[0].find("~robots is required") != std::string::npos);
  }
  // A segment cloud of 5-value descriptors to a node of the eigenvalue descriptor (8): one error line, counted.
  const fs::path report = tmp / "report.yaml";
  Child node({map_node, "__name:=segmap_map_node_dim", "_config:=" + kLocalizeConfig, "_robots:=/dim_a,/dim_b",
              "_report_yaml:=" + report.string()},
             tmp / "dim.log");
  ros::NodeHandle nh;
  ros::AsyncSpinner spinner(1);
  spinner.start();
  ros::Publisher pub = nh.advertise<sensor_msgs::PointCloud2>("/dim_a", 10);
  const auto end = Clock::now() + std::chrono::seconds(30);
  while (pub.getNumSubscribers() == 0 && node.running() && Clock::now() < end)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  REQUIRE(pub.getNumSubscribers() > 0);
  SegmentRecord s;
  s.descriptor = Eigen::VectorXf::Ones(5);
  const io::EncodedPointCloud2 enc = ros_node::encode_segment_cloud({s, s}, 5);
  sensor_msgs::PointCloud2 m;
  m.header.frame_id = "a/odom";
  m.height = 1, m.width = 2, m.point_step = enc.point_step, m.row_step = 2 * enc.point_step, m.data = enc.data;
  for (const auto& f : enc.fields) {
    sensor_msgs::PointField pf;
    pf.name = f.name, pf.offset = f.offset, pf.datatype = f.datatype, pf.count = f.count;
    m.fields.push_back(pf);
  }
  for (int i = 0; i < 3; ++i) pub.publish(m);
  const auto end2 = Clock::now() + std::chrono::seconds(10);
  while (node.log().find("[ERROR]") == std::string::npos && Clock::now() < end2)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  node.signal(SIGINT);
  const auto code = node.wait(std::chrono::seconds(10));
  const std::string log = node.log();
  INFO(log);
  REQUIRE(code.has_value());
  CHECK(*code == 0);
  std::size_t errors = 0;
  for (const auto& l : split(log, '\n'))
    if (l.find("[ERROR]") != std::string::npos) {
      ++errors;
      CHECK(l.find("5-value descriptors") != std::string::npos);
      CHECK(l.find("has 8") != std::string::npos);
    }
  CHECK(errors == 1);  // one line, however many clouds
  const std::string rep = read(report);
  INFO(rep);
  CHECK(rep.find("messages: 3, bytes: ") != std::string::npos);
  CHECK(rep.find("segments: 0, refused: 3") != std::string::npos);
}
