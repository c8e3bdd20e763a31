// ROS 1 bags as scan sources (io/rosbag_source.hpp): write_bag round trips against the KITTI folder
// it was written from, bags of other layouts written here with rosbag's own API (the oracle is what
// the test put into them, and poses computed by hand), and every broken input.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <functional>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <catch2/catch.hpp>

#include <geometry_msgs/TransformStamped.h>
#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_msgs/TFMessage.h>

#include "segmap/common/error.hpp"
#include "segmap/io/kitti.hpp"
#include "segmap/io/point_cloud2.hpp"
#include "segmap/io/rosbag_source.hpp"
#include "test_support.hpp"

using namespace segmap;
using segmap::test::TempDir;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace segmap_test {
/// A message that claims to be a sensor_msgs/PointCloud2 but is cut after its header, height, width
/// and field count: a damaged message in a bag whose index is fine.
struct CutCloud {
  ros::Time stamp;
  std::uint32_t field_count = 0;
};
}  // namespace segmap_test

namespace ros {
namespace message_traits {
template <>
struct MD5Sum<segmap_test::CutCloud> {
  static const char* value() { return MD5Sum<sensor_msgs::PointCloud2>::value(); }
  static const char* value(const segmap_test::CutCloud&) { return value(); }
};
template <>
struct DataType<segmap_test::CutCloud> {
  static const char* value() { return DataType<sensor_msgs::PointCloud2>::value(); }
  static const char* value(const segmap_test::CutCloud&) { return value(); }
};
template <>
struct Definition<segmap_test::CutCloud> {
  static const char* value() { return Definition<sensor_msgs::PointCloud2>::value(); }
  static const char* value(const segmap_test::CutCloud&) { return value(); }
};
}  // namespace message_traits
namespace serialization {
template <>
struct Serializer<segmap_test::CutCloud> {
  template <typename Stream, typename T>
  static void allInOne(Stream& stream, T m) {
    std::uint32_t seq = 0, height = 1, width = 4;
    std::string frame = "velodyne";
    stream.next(seq);
    stream.next(m.stamp);
    stream.next(frame);
    stream.next(height);
    stream.next(width);
    stream.next(m.field_count);
  }
  ROS_DECLARE_ALLINONE_SERIALIZER
};
}  // namespace serialization
}  // namespace ros

namespace {

// ---------------------------------------------------------------------------------------------
// Helpers

Pose random_pose(std::mt19937& rng, double scale = 30.0) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Pose T = Pose::Identity();
  T.linear() = Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(u(rng), u(rng), u(rng)) * scale;
  return T;
}

Pose yaw_pose(double yaw, const Eigen::Vector3d& t) {
  Pose T = Pose::Identity();
  T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = t;
  return T;
}

double max_abs_diff(const Pose& a, const Pose& b) { return (a.matrix() - b.matrix()).cwiseAbs().maxCoeff(); }

ros::Time at(double s) {  // exact to the nanosecond for the few-decimal stamps used here
  ros::Time t;
  t.fromNSec(static_cast<std::uint64_t>(std::llround(s * 1e9)));
  return t;
}

geometry_msgs::Transform transform_msg(const Pose& T) {
  geometry_msgs::Transform m;
  const Eigen::Quaterniond q(T.linear());
  m.translation.x = T.translation().x();
  m.translation.y = T.translation().y();
  m.translation.z = T.translation().z();
  m.rotation.x = q.x();
  m.rotation.y = q.y();
  m.rotation.z = q.z();
  m.rotation.w = q.w();
  return m;
}

nav_msgs::Odometry odometry_msg(const ros::Time& stamp, const std::string& frame, const std::string& child,
                                const Pose& T) {
  nav_msgs::Odometry m;
  m.header.stamp = stamp;
  m.header.frame_id = frame;
  m.child_frame_id = child;
  const geometry_msgs::Transform t = transform_msg(T);
  m.pose.pose.position.x = t.translation.x;
  m.pose.pose.position.y = t.translation.y;
  m.pose.pose.position.z = t.translation.z;
  m.pose.pose.orientation = t.rotation;
  return m;
}

tf2_msgs::TFMessage tf_msg(const ros::Time& stamp, const std::string& parent, const std::string& child,
                           const Pose& T) {
  geometry_msgs::TransformStamped ts;
  ts.header.stamp = stamp;
  ts.header.frame_id = parent;
  ts.child_frame_id = child;
  ts.transform = transform_msg(T);
  tf2_msgs::TFMessage m;
  m.transforms.push_back(ts);
  return m;
}

struct Field {
  std::string name;
  std::uint32_t offset;
  io::PointFieldType type;
};

void put(std::uint8_t* p, io::PointFieldType t, double v) {
  using FT = io::PointFieldType;
  auto store = [p](auto x) { std::memcpy(p, &x, sizeof x); };
  switch (t) {
    case FT::kInt8: store(static_cast<std::int8_t>(v)); break;
    case FT::kUint8: store(static_cast<std::uint8_t>(v)); break;
    case FT::kInt16: store(static_cast<std::int16_t>(v)); break;
    case FT::kUint16: store(static_cast<std::uint16_t>(v)); break;
    case FT::kInt32: store(static_cast<std::int32_t>(v)); break;
    case FT::kUint32: store(static_cast<std::uint32_t>(v)); break;
    case FT::kFloat32: store(static_cast<float>(v)); break;
    case FT::kFloat64: store(v); break;
  }
}

/// A PointCloud2 laid out by hand: value(point, field index) for each field; padding bytes 0xCD.
sensor_msgs::PointCloud2 make_cloud(const ros::Time& stamp, const std::string& frame, std::uint32_t height,
                                    std::uint32_t width, std::uint32_t point_step, std::uint32_t row_step,
                                    const std::vector<Field>& fields,
                                    const std::function<double(std::size_t, std::size_t)>& value) {
  sensor_msgs::PointCloud2 m;
  m.header.stamp = stamp;
  m.header.frame_id = frame;
  m.height = height;
  m.width = width;
  for (const Field& f : fields) {
    sensor_msgs::PointField pf;
    pf.name = f.name;
    pf.offset = f.offset;
    pf.datatype = static_cast<std::uint8_t>(f.type);
    pf.count = 1;
    m.fields.push_back(pf);
  }
  m.is_bigendian = false;
  m.point_step = point_step;
  m.row_step = row_step;
  m.data.assign(static_cast<std::size_t>(height) * row_step, 0xCD);
  std::size_t k = 0;
  for (std::uint32_t r = 0; r < height; ++r)
    for (std::uint32_t c = 0; c < width; ++c, ++k)
      for (std::size_t j = 0; j < fields.size(); ++j)
        put(m.data.data() + static_cast<std::size_t>(r) * row_step + static_cast<std::size_t>(c) * point_step +
                fields[j].offset,
            fields[j].type, value(k, j));
  m.is_dense = true;
  return m;
}

/// A float32 x y z cloud of `n` points (x = point index + offset).
sensor_msgs::PointCloud2 xyz_cloud(const ros::Time& stamp, const std::string& frame = "velodyne",
                                   std::size_t n = 4, double offset = 0.0) {
  using FT = io::PointFieldType;
  return make_cloud(stamp, frame, 1, static_cast<std::uint32_t>(n), 12, static_cast<std::uint32_t>(12 * n),
                    {{"x", 0, FT::kFloat32}, {"y", 4, FT::kFloat32}, {"z", 8, FT::kFloat32}},
                    [&](std::size_t k, std::size_t j) { return j == 0 ? k + offset : 1.0 + j; });
}

/// The message of the InputError `f` throws (fails the test when it throws nothing or another type).
std::string input_error(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    const std::string what = e.what();
    CHECK(what.find('\n') == std::string::npos);  // one line
    return what;
  } catch (const std::exception& e) {
    FAIL("not an InputError: " << e.what());
  }
  FAIL("no InputError");
  return {};
}

std::string read_all(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

/// A small KITTI sequence "04": random scans (one of them empty), times starting at 0.25 s, poses,
/// a calibration that is not the identity.
struct KittiDrive {
  TempDir dir{"segmap-rosbag"};
  fs::path root = dir / "kitti";
  static constexpr std::size_t kFrames = 6;

  KittiDrive() {
    std::mt19937 rng(42);
    io::KittiWriter w(root, "04");
    io::Calibration calib;
    calib.Tr = random_pose(rng, 1.0);
    w.write_calibration(calib);
    std::normal_distribution<float> g(0.f, 20.f);
    std::vector<double> times;
    PoseList poses_cam0;
    double t = 0.25;
    for (std::size_t f = 0; f < kFrames; ++f) {
      PointCloud pc(f == 3 ? 0 : 300 + 97 * f);
      for (auto& p : pc) p = {g(rng), g(rng), g(rng), std::abs(g(rng)) / 40.f};
      w.write_scan(f, pc);
      times.push_back(t);
      t += 0.1 + 0.0003 * static_cast<double>(rng() % 100);
      poses_cam0.push_back(io::cam0_pose_from_velo(random_pose(rng), calib.Tr));
    }
    w.write_times(times);
    w.write_poses(poses_cam0);
  }
  io::KittiSequence open() const { return io::KittiSequence::open(root, "04"); }
};

io::KittiSequence open_bag(const fs::path& bag, const io::BagSourceConfig& c) {
  return io::KittiSequence::from_source(io::open_bag_source(bag, c));
}

io::BagSourceConfig config(const std::string& topic, const std::string& odometry = "", const std::string& tf = "") {
  io::BagSourceConfig c;
  c.topic = topic;
  c.odometry_topic = odometry;
  c.tf_fixed_frame = tf;
  return c;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// write_bag -> open_bag_source

TEST_CASE("a bag written by write_bag reads back the KITTI folder's scans, times and poses", "[rosbag]") {
  KittiDrive drive;
  const io::KittiSequence kitti = drive.open();
  REQUIRE(kitti.frames().size() == KittiDrive::kFrames);
  const fs::path bag = drive.dir / "out" / "drive.bag";
  io::BagWriteConfig wc;
  wc.start_time_s = 1.6e9 + 0.5;
  io::write_bag(bag, kitti, wc);
  REQUIRE(fs::is_regular_file(bag));
  for (const auto& e : fs::directory_iterator(bag.parent_path()))
    CHECK(e.path().filename().string().find(".tmp-") == std::string::npos);

  // The stamps in the bag, read with rosbag itself: start_time_s + time(frame), to the nanosecond.
  {
    rosbag::Bag b(bag.string(), rosbag::bagmode::Read);
    rosbag::View v(b, rosbag::TopicQuery(std::vector<std::string>{"/points"}));
    std::size_t k = 0;
    for (const rosbag::MessageInstance& m : v) {
      const auto cloud = m.instantiate<sensor_msgs::PointCloud2>();
      REQUIRE(cloud);
      const std::int64_t expected = 1600000000500000000LL + std::llround(kitti.time(kitti.frames()[k]) * 1e9);
      CHECK(static_cast<std::int64_t>(cloud->header.stamp.toNSec()) == expected);
      CHECK(m.getTime() == cloud->header.stamp);
      CHECK(cloud->header.frame_id == "velodyne");
      ++k;
    }
    CHECK(k == KittiDrive::kFrames);
  }

  auto check_same = [&](const io::KittiSequence& s, bool with_poses) {
    REQUIRE(s.frames().size() == KittiDrive::kFrames);
    CHECK(s.sequence() == "drive");
    CHECK(s.sequence_dir() == bag);
    CHECK_FALSE(s.needs_deskew());
    CHECK(s.scan_path(2).string() == bag.string() + ":/points message 2");
    const double t0 = kitti.time(0);
    for (std::size_t f = 0; f < KittiDrive::kFrames; ++f) {
      CAPTURE(f);
      const io::Scan a = kitti.read_scan(f, false);
      const io::Scan b = s.read_scan(f, false);
      REQUIRE(a.points.size() == b.points.size());
      CHECK(std::memcmp(a.points.data(), b.points.data(), a.points.size() * sizeof(PointXYZI)) == 0);
      CHECK(b.point_times.empty());
      CHECK(s.time(f) == Approx(kitti.time(f) - t0).margin(1e-9).epsilon(0));
      if (with_poses) CHECK(max_abs_diff(s.pose_velo(f), kitti.pose_velo(f)) < 1e-9);
    }
    CHECK(s.scan_problems().empty_files == 1);  // frame 3, an empty scan
    CHECK(s.has_poses() == with_poses);
  };
  SECTION("poses from the odometry topic") { check_same(open_bag(bag, config("/points", "/odom")), true); }
  SECTION("poses from /tf") { check_same(open_bag(bag, config("points", "", "odom")), true); }
  SECTION("no poses") { check_same(open_bag(bag, config("/points")), false); }
  SECTION("reads from several threads at once") {
    const io::KittiSequence s = open_bag(bag, config("/points"));
    std::vector<std::thread> threads;
    std::vector<int> mismatches(4, 0);
    for (int i = 0; i < 4; ++i)
      threads.emplace_back([&, i] {
        for (int round = 0; round < 20; ++round)
          for (std::size_t f = 0; f < KittiDrive::kFrames; ++f) {
            const std::size_t g = (f + static_cast<std::size_t>(i) + static_cast<std::size_t>(round)) % KittiDrive::kFrames;
            const io::Scan a = kitti.read_scan(g, false), b = s.read_scan(g, false);
            if (a.points.size() != b.points.size() ||
                std::memcmp(a.points.data(), b.points.data(), a.points.size() * sizeof(PointXYZI)) != 0)
              ++mismatches[static_cast<std::size_t>(i)];
          }
      });
    for (auto& t : threads) t.join();
    CHECK(mismatches == std::vector<int>(4, 0));
  }
}

TEST_CASE("write_bag leaves nothing behind when it fails", "[rosbag]") {
  KittiDrive drive;
  const io::KittiSequence kitti = drive.open();
  SECTION("the bag path is a folder") {
    const fs::path bag = drive.dir / "a-folder.bag";
    fs::create_directories(bag);
    CHECK_THROWS_AS(io::write_bag(bag, kitti), OutputError);
    CHECK(fs::is_directory(bag));
  }
  SECTION("a scan disappears while it is written") {
    fs::remove(drive.root / "sequences" / "04" / "velodyne" / "000004.bin");
    CHECK_THROWS_AS(io::write_bag(drive.dir / "drive.bag", kitti), InputError);
    CHECK_FALSE(fs::exists(drive.dir / "drive.bag"));
  }
  for (const auto& e : fs::directory_iterator(drive.dir.path()))
    CHECK(e.path().filename().string().find(".tmp-") == std::string::npos);
}

// ---------------------------------------------------------------------------------------------
// Bags written here with rosbag's API

TEST_CASE("PointCloud2 layouts: float64 x y z, uint16 intensity, padded rows, time fields", "[rosbag]") {
  using FT = io::PointFieldType;
  TempDir dir("segmap-rosbag");
  const fs::path bag = dir / "layouts.bag";
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-60.0, 60.0);
  // Values per (message, point, field), kept as the oracle.
  const std::size_t kMessages = 3;
  const std::uint32_t H = 4, W = 7;
  std::vector<std::vector<std::array<double, 5>>> f64_values(kMessages);
  std::vector<std::vector<std::array<double, 4>>> s_values(kMessages);
  {
    rosbag::Bag b(bag.string(), rosbag::bagmode::Write);
    for (std::size_t i = 0; i < kMessages; ++i) {
      const ros::Time stamp = at(50.0 + 0.1 * static_cast<double>(i));
      // /f64: x y z float64, intensity uint16, t uint32 ns; 4 rows of 7 points of 40 bytes, rows
      // padded by 16 bytes.
      auto& v = f64_values[i];
      for (std::size_t k = 0; k < H * W; ++k)
        v.push_back({u(rng), u(rng), u(rng), static_cast<double>(rng() % 65536), 1000.0 * static_cast<double>(k) + 7});
      b.write("/f64", stamp,
              make_cloud(stamp, "os_sensor", H, W, 40, W * 40 + 16,
                         {{"x", 0, FT::kFloat64}, {"y", 8, FT::kFloat64}, {"z", 16, FT::kFloat64},
                          {"intensity", 24, FT::kUint16}, {"t", 28, FT::kUint32}},
                         [&](std::size_t k, std::size_t j) { return v[k][j]; }));
      // /plain: x y z float32, no intensity, no time.
      b.write("/plain", stamp, xyz_cloud(stamp, "velodyne", 5, 10.0 * static_cast<double>(i)));
      // /velodyne_points: x y z intensity float32, time float32 seconds.
      auto& sv = s_values[i];
      for (std::size_t k = 0; k < 9; ++k)
        sv.push_back({u(rng), u(rng), u(rng), -0.1 + 0.01 * static_cast<double>(k)});
      b.write("/velodyne_points", stamp,
              make_cloud(stamp, "velodyne", 1, 9, 24, 9 * 24,
                         {{"x", 0, FT::kFloat32}, {"y", 4, FT::kFloat32}, {"z", 8, FT::kFloat32},
                          {"time", 16, FT::kFloat32}},
                         [&](std::size_t k, std::size_t j) { return sv[k][j]; }));
    }
    b.close();
  }

  SECTION("float64 x y z, uint16 intensity, uint32 ns time, height > 1 with row padding") {
    const io::SourceDescription d = io::open_bag_source(bag, config("/f64"));
    CHECK(d.frames == kMessages);
    CHECK(d.has_point_times);
    CHECK(d.poses.empty());
    REQUIRE(d.times.size() == kMessages);
    CHECK(d.times[2] == Approx(0.2).margin(1e-12).epsilon(0));
    for (std::size_t i = 0; i < kMessages; ++i) {
      const io::RawScan s = d.reader->read(i);
      REQUIRE(s.points.size() == H * W);
      REQUIRE(s.point_times.size() == H * W);
      CHECK_FALSE(s.no_intensity);
      for (std::size_t k = 0; k < H * W; ++k) {
        CAPTURE(i, k);
        const auto& v = f64_values[i][k];
        CHECK(s.points[k].x == static_cast<float>(v[0]));
        CHECK(s.points[k].y == static_cast<float>(v[1]));
        CHECK(s.points[k].z == static_cast<float>(v[2]));
        CHECK(s.points[k].intensity == static_cast<float>(v[3]));
        CHECK(s.point_times[k] == Approx(1e-9 * v[4]).margin(1e-12).epsilon(0));  // ns offsets from the stamp, kept
      }
    }
    // Per-point times make the sequence one to de-skew (motion_compensated: auto).
    CHECK(io::KittiSequence::from_source(d).needs_deskew());
  }
  SECTION("no intensity") {
    const io::SourceDescription d = io::open_bag_source(bag, config("/plain"));
    CHECK_FALSE(d.has_point_times);
    const io::RawScan s = d.reader->read(1);
    REQUIRE(s.points.size() == 5);
    CHECK(s.no_intensity);
    for (std::size_t k = 0; k < 5; ++k) {
      CHECK(s.points[k].x == static_cast<float>(10.0 + static_cast<double>(k)));
      CHECK(s.points[k].y == 2.0f);
      CHECK(s.points[k].z == 3.0f);
      CHECK(s.points[k].intensity == 0.0f);
    }
    CHECK(d.reader->name(1) == bag.string() + ":/plain message 1");
  }
  SECTION("float32 time in seconds") {
    const io::SourceDescription d = io::open_bag_source(bag, config("/velodyne_points"));
    CHECK(d.has_point_times);
    const io::RawScan s = d.reader->read(2);
    REQUIRE(s.point_times.size() == 9);
    for (std::size_t k = 0; k < 9; ++k) {
      const auto& v = s_values[2][k];
      CHECK(s.points[k].x == static_cast<float>(v[0]));
      CHECK(s.point_times[k] == static_cast<float>(v[3]));  // Velodyne's times in [-0.1, 0], relative to the stamp, kept
    }
  }
  SECTION("write_bag keeps the per-point times of a sequence that has them") {
    const io::KittiSequence src = io::KittiSequence::from_source(io::open_bag_source(bag, config("/velodyne_points")));
    const fs::path again = dir / "again.bag";
    io::write_bag(again, src);
    const io::KittiSequence s = io::KittiSequence::from_source(io::open_bag_source(again, config("/points")));
    REQUIRE(s.frames().size() == kMessages);
    CHECK_FALSE(s.has_poses());
    for (std::size_t f = 0; f < kMessages; ++f) {
      const io::Scan a = src.read_scan(f, false), b = s.read_scan(f, false);
      REQUIRE(a.point_times.size() == 9);
      CHECK(std::memcmp(a.points.data(), b.points.data(), a.points.size() * sizeof(PointXYZI)) == 0);
      CHECK(a.point_times == b.point_times);
      CHECK(s.time(f) == Approx(src.time(f)).margin(1e-9).epsilon(0));
    }
  }
  SECTION("time_unit overrides auto") {
    io::BagSourceConfig c = config("/f64");
    c.time_unit = "us";  // the uint32 field read as microseconds: 1000x longer
    const io::RawScan s = io::open_bag_source(bag, c).reader->read(0);
    CHECK(s.point_times[3] == Approx(3.007e-3).epsilon(1e-6));  // (1000 * 3 + 7) us
    c.time_unit = "fortnights";
    CHECK_THROWS_AS(io::open_bag_source(bag, c), ConfigError);
  }
}

TEST_CASE("odometry at another rate is interpolated at the scans' stamps, through a static transform",
          "[rosbag]") {
  TempDir dir("segmap-rosbag");
  const fs::path bag = dir / "odom.bag";
  // Clouds at 10 Hz from 100.00 s in frame velodyne; odometry of base_link at 25 Hz from 99.99 s:
  // yaw 0.3 rad and translation (k, 2 k^2, 0.5 k) at message k, so that a scan between messages
  // k and k+1 at fraction s has yaw 0.3 (k + s) and translation (1 - s) p_k + s p_{k+1}.
  // base_link -> velodyne on /tf_static: 1.5 m forward, 1.8 m up, yawed by 90 degrees.
  const Pose base_velo = yaw_pose(M_PI / 2, {1.5, 0.0, 1.8});
  auto odom_pose = [](int k) {
    return yaw_pose(0.3 * k, {static_cast<double>(k), 2.0 * k * k, 0.5 * k});
  };
  {
    rosbag::Bag b(bag.string(), rosbag::bagmode::Write);
    b.write("/tf_static", at(99.0), tf_msg(at(99.0), "base_link", "velodyne", base_velo));
    for (int k = 0; k < 9; ++k) {
      const ros::Time t = at(99.99 + 0.04 * k);
      b.write("/odom", t, odometry_msg(t, "odom", "base_link", odom_pose(k)));
    }
    for (int i = 0; i < 4; ++i) b.write("/points", at(100.0 + 0.1 * i), xyz_cloud(at(100.0 + 0.1 * i)));
    b.close();
  }
  const io::SourceDescription d = io::open_bag_source(bag, config("/points", "/odom"));
  REQUIRE(d.frames == 4);
  REQUIRE(d.poses.size() == 4);
  CHECK(d.poses_origin.string() == bag.string() + ":/odom");
  // Scan i at 100.0 + 0.1 i lies after odometry message k = floor((0.01 + 0.1 i) / 0.04) at
  // fraction s: scan 0: k 0, s 0.25; scan 1: k 2, s 0.75; scan 2: k 5, s 0.25; scan 3: k 7, s 0.75.
  const int ks[4] = {0, 2, 5, 7};
  const double ss[4] = {0.25, 0.75, 0.25, 0.75};
  for (int i = 0; i < 4; ++i) {
    CAPTURE(i);
    const int k = ks[i];
    const double s = ss[i];
    const Eigen::Vector3d pk(k, 2.0 * k * k, 0.5 * k), pk1(k + 1, 2.0 * (k + 1) * (k + 1), 0.5 * (k + 1));
    const Pose odom_at = yaw_pose(0.3 * (k + s), (1 - s) * pk + s * pk1);
    CHECK(max_abs_diff(d.poses[static_cast<std::size_t>(i)], odom_at * base_velo) < 1e-9);
    CHECK(d.times[static_cast<std::size_t>(i)] == Approx(0.1 * i).margin(1e-12).epsilon(0));
  }
}

TEST_CASE("poses from /tf and /tf_static in a fixed frame", "[rosbag]") {
  TempDir dir("segmap-rosbag");
  const fs::path bag = dir / "tf.bag";
  // /tf: odom -> base_link at 20 Hz (yaw 0.2 rad and 1 m along x a message) from 9.98 s, its frame
  // ids written with tf's leading slash; /tf_static: map -> odom and base_link -> lidar.
  const Pose map_odom = yaw_pose(-0.7, {100.0, -50.0, 3.0});
  const Pose base_lidar = yaw_pose(0.1, {0.3, 0.2, 1.2});
  {
    rosbag::Bag b(bag.string(), rosbag::bagmode::Write);
    tf2_msgs::TFMessage statics = tf_msg(at(9.0), "map", "odom", map_odom);
    statics.transforms.push_back(tf_msg(at(9.0), "base_link", "lidar", base_lidar).transforms[0]);
    b.write("/tf_static", at(9.0), statics);
    for (int k = 0; k < 12; ++k) {
      const ros::Time t = at(9.98 + 0.05 * k);
      b.write("/tf", t, tf_msg(t, "/odom", "/base_link", yaw_pose(0.2 * k, {1.0 * k, 0.0, 0.0})));
    }
    for (int i = 0; i < 5; ++i) b.write("/lidar", at(10.0 + 0.1 * i), xyz_cloud(at(10.0 + 0.1 * i), "lidar"));
    b.close();
  }
  const io::KittiSequence s = open_bag(bag, config("/lidar", "", "map"));
  REQUIRE(s.frames().size() == 5);
  // Scan i at 10.0 + 0.1 i: 0.02 + 0.1 i after the first /tf message, i.e. message k = 2 i at
  // fraction 0.4.
  for (int i = 0; i < 5; ++i) {
    CAPTURE(i);
    const double k = 2.0 * i + 0.4;
    const Pose expected = map_odom * yaw_pose(0.2 * k, {k, 0.0, 0.0}) * base_lidar;
    CHECK(max_abs_diff(s.pose_velo(static_cast<std::size_t>(i)), expected) < 1e-9);
  }
  SECTION("a fixed frame the transforms do not reach") {
    const std::string e = input_error([&] { io::open_bag_source(bag, config("/lidar", "", "world")); });
    CHECK_THAT(e, Contains(bag.string()) && Contains("scan 0") && Contains("'lidar'") && Contains("'world'"));
  }
}

// ---------------------------------------------------------------------------------------------
// Broken inputs

TEST_CASE("broken bags: one InputError naming the file and the cause", "[rosbag]") {
  TempDir dir("segmap-rosbag");
  // A good bag: 6 clouds at 10 Hz from 20 s, odometry of velodyne at 20 Hz covering them.
  const fs::path good = dir / "good.bag";
  {
    rosbag::Bag b(good.string(), rosbag::bagmode::Write);
    for (int k = 0; k < 11; ++k) {
      const ros::Time t = at(20.0 + 0.05 * k);
      b.write("/odom", t, odometry_msg(t, "odom", "velodyne", yaw_pose(0.01 * k, {0.1 * k, 0, 0})));
    }
    for (int i = 0; i < 6; ++i) b.write("/points", at(20.0 + 0.1 * i), xyz_cloud(at(20.0 + 0.1 * i), "velodyne", 2000));
    b.close();
  }
  REQUIRE(io::open_bag_source(good, config("/points", "/odom")).poses.size() == 6);

  SECTION("no such file") {
    const fs::path p = dir / "missing.bag";
    CHECK_THAT(input_error([&] { io::open_bag_source(p, config("/points")); }),
               Contains(p.string()) && Contains("no such file"));
  }
  SECTION("a file that is not a bag") {
    const fs::path p = dir / "notes.bag";
    test::write_text(p, "these are not the messages you are looking for\n");
    CHECK_THAT(input_error([&] { io::open_bag_source(p, config("/points")); }),
               Contains(p.string()) && Contains("not a readable ROS 1 bag: not a bag"));
  }
  SECTION("a truncated bag") {
    const fs::path p = dir / "truncated.bag";
    const std::string bytes = read_all(good);
    REQUIRE(bytes.size() > 1000);
    test::write_text(p, bytes.substr(0, bytes.size() / 2));
    CHECK_THAT(input_error([&] { io::open_bag_source(p, config("/points")); }),
               Contains(p.string()) && Contains("not a readable ROS 1 bag: truncated or corrupt"));
    // Cut elsewhere: in the version line, the file header, the chunks, the index at the end.
    for (const std::size_t size : {std::size_t{5}, std::size_t{100}, bytes.size() / 4, bytes.size() * 3 / 4,
                                   bytes.size() - 40, bytes.size() - 1}) {
      CAPTURE(size);
      test::write_text(p, bytes.substr(0, size));
      CHECK_THAT(input_error([&] { io::open_bag_source(p, config("/points", "/odom")); }),
                 Contains(p.string()) && Contains("not a readable ROS 1 bag: truncated or corrupt"));
    }
    test::write_text(p, "");
    CHECK_THAT(input_error([&] { io::open_bag_source(p, config("/points")); }),
               Contains(p.string()) && Contains("the file is empty"));
  }
  SECTION("no such topic: the bag's topics are listed") {
    CHECK_THAT(input_error([&] { io::open_bag_source(good, config("/velodyne_points")); }),
               Contains(good.string()) && Contains("no topic /velodyne_points") &&
                   Contains("/points (sensor_msgs/PointCloud2)") && Contains("/odom (nav_msgs/Odometry)"));
    CHECK_THAT(input_error([&] { io::open_bag_source(good, config("/points", "/odometry")); }),
               Contains(good.string()) && Contains("no odometry topic /odometry"));
  }
  SECTION("a topic of the wrong type") {
    CHECK_THAT(input_error([&] { io::open_bag_source(good, config("/odom")); }),
               Contains(good.string()) && Contains("/odom holds nav_msgs/Odometry messages, not sensor_msgs/PointCloud2"));
    CHECK_THAT(input_error([&] { io::open_bag_source(good, config("/points", "/points")); }),
               Contains(good.string()) && Contains("/points holds sensor_msgs/PointCloud2 messages, not nav_msgs/Odometry"));
  }
  SECTION("a message without x") {
    const fs::path p = dir / "no-x.bag";
    {
      rosbag::Bag b(p.string(), rosbag::bagmode::Write);
      b.write("/points", at(5.0), xyz_cloud(at(5.0)));
      sensor_msgs::PointCloud2 bad = xyz_cloud(at(5.1));
      bad.fields.erase(bad.fields.begin());
      b.write("/points", at(5.1), bad);
      b.close();
    }
    CHECK_THAT(input_error([&] { io::open_bag_source(p, config("/points")); }),
               Contains(p.string() + ":/points message 1: no 'x' field (fields: y z)"));
  }
  SECTION("a damaged message") {
    const fs::path p = dir / "damaged.bag";
    for (const std::uint32_t fields : {0u, 3u, 0xFFFFFFF0u}) {  // cut after the field count; a count beyond the message
      CAPTURE(fields);
      {
        rosbag::Bag b(p.string(), rosbag::bagmode::Write);
        b.write("/points", at(5.0), xyz_cloud(at(5.0)));
        b.write("/points", at(5.1), segmap_test::CutCloud{at(5.1), fields});
        b.close();
      }
      CHECK_THAT(input_error([&] { io::open_bag_source(p, config("/points")); }),
                 Contains(p.string() + ":/points message 1: cannot read the message"));
    }
  }
  SECTION("stamps that do not increase") {
    const fs::path p = dir / "stamps.bag";
    {
      rosbag::Bag b(p.string(), rosbag::bagmode::Write);
      // Recorded in this order (bag times increase), header stamps 10.0, 10.2, 10.1.
      b.write("/points", at(10.0), xyz_cloud(at(10.0)));
      b.write("/points", at(10.3), xyz_cloud(at(10.2)));
      b.write("/points", at(10.4), xyz_cloud(at(10.1)));
      b.close();
    }
    CHECK_THAT(input_error([&] { io::open_bag_source(p, config("/points")); }),
               Contains(p.string()) && Contains("/points message 2") && Contains("10.100000000") &&
                   Contains("message 1's 10.200000000") && Contains("strictly increase"));
  }
  SECTION("a scan outside the odometry's span") {
    const fs::path p = dir / "span.bag";
    {
      rosbag::Bag b(p.string(), rosbag::bagmode::Write);
      for (int k = 0; k < 5; ++k) {
        const ros::Time t = at(30.0 + 0.05 * k);  // 30.0 .. 30.2
        b.write("/odom", t, odometry_msg(t, "odom", "velodyne", yaw_pose(0, {0.1 * k, 0, 0})));
      }
      // 30.24 is within half a scan period (0.05 s) of the last odometry: its pose; 30.4 is not.
      for (const double t : {30.0, 30.1, 30.2, 30.24, 30.4}) b.write("/points", at(t), xyz_cloud(at(t)));
      b.close();
    }
    CHECK_THAT(input_error([&] { io::open_bag_source(p, config("/points", "/odom")); }),
               Contains(p.string()) && Contains("scan 4") && Contains("30.400000000") &&
                   Contains("[30.000000000, 30.200000000]") && Contains("/odom"));
  }
  SECTION("an odometry child frame /tf_static does not link to the clouds' frame") {
    const fs::path p = dir / "frames.bag";
    {
      rosbag::Bag b(p.string(), rosbag::bagmode::Write);
      b.write("/odom", at(1.0), odometry_msg(at(1.0), "odom", "base_link", Pose::Identity()));
      b.write("/points", at(1.0), xyz_cloud(at(1.0), "velodyne"));
      b.close();
    }
    CHECK_THAT(input_error([&] { io::open_bag_source(p, config("/points", "/odom")); }),
               Contains(p.string()) && Contains("'base_link'") && Contains("'velodyne'") && Contains("/tf_static"));
  }
  SECTION("configurations that cannot be used are ConfigErrors") {
    CHECK_THROWS_AS(io::open_bag_source(good, config("")), ConfigError);
    CHECK_THROWS_AS(io::open_bag_source(good, config("/points", "/odom", "map")), ConfigError);
  }
}
