// Scan sources other than a KITTI folder: folders of .bin / .pcd / .ply scans with KITTI or TUM
// trajectories (io/scan_folder.hpp), the command-line choice of a source (app/scan_source.hpp),
// and segmap-convert between layouts.

#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <random>

#include <unistd.h>

#include <catch2/catch.hpp>
#include <pcl/PCLPointCloud2.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>

#include "segmap/app/scan_source.hpp"
#include "segmap/common/error.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/io/kitti.hpp"
#include "segmap/io/point_cloud2.hpp"
#include "segmap/io/point_cloud_file.hpp"
#include "segmap/io/scan_folder.hpp"
#include "segmap/io/trajectory_file.hpp"
#include "test_support.hpp"

using namespace segmap;
using segmap::test::TempDir;
using segmap::test::write_text;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

Pose random_pose(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Pose T = Pose::Identity();
  T.linear() = Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(u(rng), u(rng), u(rng)) * 50.0;
  return T;
}

PointCloud random_cloud(std::mt19937& rng, std::size_t n) {
  std::normal_distribution<float> g(0.f, 20.f);
  PointCloud pc(n);
  for (auto& p : pc) p = {g(rng), g(rng), g(rng), std::abs(g(rng)) / 40.f};
  return pc;
}

// A KITTI sequence of `n` random scans with an identity calibration, poses and times.
struct Drive {
  std::vector<PointCloud> scans;
  PoseList poses;
  std::vector<double> times;
};

Drive write_kitti(const fs::path& root, std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  Drive d;
  io::KittiWriter w(root, "00");
  w.write_calibration(io::Calibration{});
  for (std::size_t k = 0; k < n; ++k) {
    d.scans.push_back(random_cloud(rng, 50 + 10 * k));
    d.poses.push_back(random_pose(rng));
    d.times.push_back(0.1 * double(k) + 0.01 * double(k * k));
    w.write_scan(k, d.scans.back());
  }
  w.write_times(d.times);
  w.write_poses(d.poses);
  return d;
}

std::string kitti_lines(const PoseList& poses) { return io::format_poses(poses); }

std::string tum_lines(const PoseList& poses, const std::vector<double>& times) {
  std::string s = "# timestamp tx ty tz qx qy qz qw\n";
  char buf[256];
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const Eigen::Quaterniond q(poses[i].linear());
    const Eigen::Vector3d t = poses[i].translation();
    std::snprintf(buf, sizeof buf, "%.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n", times[i], t.x(), t.y(), t.z(),
                  q.x(), q.y(), q.z(), q.w());
    s += buf;
  }
  return s;
}

// A PCD written by PCL itself (not by our writer), with fields of other types than ours:
// x y z float64, intensity uint8, a per-point time as uint32 nanoseconds, and an unused field.
void write_foreign_pcd(const fs::path& path, const PointCloud& pts, const std::vector<std::uint32_t>& t_ns,
                       bool binary) {
  pcl::PCLPointCloud2 blob;
  auto field = [&](const char* name, std::uint32_t offset, std::uint8_t type) {
    pcl::PCLPointField f;
    f.name = name;
    f.offset = offset;
    f.datatype = type;
    f.count = 1;
    blob.fields.push_back(f);
  };
  field("x", 0, pcl::PCLPointField::FLOAT64);
  field("y", 8, pcl::PCLPointField::FLOAT64);
  field("z", 16, pcl::PCLPointField::FLOAT64);
  field("ring", 24, pcl::PCLPointField::UINT16);
  field("intensity", 26, pcl::PCLPointField::UINT8);
  field("t", 28, pcl::PCLPointField::UINT32);
  blob.point_step = 32;
  blob.height = 1;
  blob.width = std::uint32_t(pts.size());
  blob.row_step = blob.point_step * blob.width;
  blob.is_dense = true;
  blob.data.assign(blob.row_step, 0);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    std::uint8_t* p = blob.data.data() + i * blob.point_step;
    const double x = pts[i].x, y = pts[i].y, z = pts[i].z;
    const std::uint8_t in = std::uint8_t(i % 256);
    const std::uint16_t ring = std::uint16_t(i % 64);
    std::memcpy(p, &x, 8);
    std::memcpy(p + 8, &y, 8);
    std::memcpy(p + 16, &z, 8);
    std::memcpy(p + 24, &ring, 2);
    std::memcpy(p + 26, &in, 1);
    std::memcpy(p + 28, &t_ns[i], 4);
  }
  pcl::PCDWriter writer;
  REQUIRE(writer.write(path.string(), blob, Eigen::Vector4f::Zero(), Eigen::Quaternionf::Identity(), binary) == 0);
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace

TEST_CASE("a folder of .bin scans with a KITTI trajectory and times reads like the KITTI folder", "[scan_folder]") {
  TempDir d;
  const Drive drive = write_kitti(d.path(), 6, 1);
  const auto kitti = io::KittiSequence::open(d.path(), "00");
  // The folder: the same .bin files under other names (sorted by name), the trajectory and times.
  fs::create_directories(d / "scans");
  for (std::size_t k = 0; k < drive.scans.size(); ++k)
    fs::copy_file(kitti.scan_path(k), d / ("scans/scan_" + std::string(1, char('a' + k)) + ".bin"));
  write_text(d / "traj.txt", kitti_lines(drive.poses));
  write_text(d / "times.txt", "0\n0.11\n0.24\n0.39\n0.56\n0.75\n");
  io::ScanFolderConfig fc;
  fc.trajectory = (d / "traj.txt").string();
  fc.times = (d / "times.txt").string();
  const auto seq = io::KittiSequence::from_source(io::open_scan_folder(d / "scans", fc));
  REQUIRE(seq.frames().size() == 6);
  for (std::size_t k = 0; k < 6; ++k) {
    const auto a = kitti.read_scan(k), b = seq.read_scan(k);
    REQUIRE(a.points.size() == b.points.size());
    CHECK(std::memcmp(a.points.data(), b.points.data(), a.points.size() * sizeof(PointXYZI)) == 0);
    CHECK(seq.pose_velo(k).isApprox(kitti.pose_velo(k), 1e-12));
    CHECK(seq.time(k) == Approx(kitti.time(k)).margin(1e-12));
  }
  CHECK(!seq.needs_deskew());
  CHECK(seq.sequence() == "scans");
  CHECK_THAT(seq.scan_path(2).string(), Contains("scan_c.bin"));
}

TEST_CASE("a TUM trajectory gives the poses and times of a folder", "[scan_folder]") {
  TempDir d;
  std::mt19937 rng(3);
  PoseList poses;
  std::vector<double> times;
  fs::create_directories(d / "scans");
  for (int k = 0; k < 4; ++k) {
    poses.push_back(random_pose(rng));
    times.push_back(1.7e9 + 0.1 * k);
    const PointCloud pc = random_cloud(rng, 20);
    io::write_file_atomic(d / ("scans/" + io::frame_name(std::size_t(k)) + ".bin"), pc.data(), pc.size() * 16);
  }
  write_text(d / "traj.tum", tum_lines(poses, times));
  const auto t = io::read_trajectory(d / "traj.tum");
  CHECK(t.format == "tum");
  REQUIRE(t.poses.size() == 4);
  for (int k = 0; k < 4; ++k) CHECK(t.poses[k].isApprox(poses[k], 1e-9));
  io::ScanFolderConfig fc;
  fc.trajectory = (d / "traj.tum").string();
  const auto seq = io::KittiSequence::from_source(io::open_scan_folder(d / "scans", fc));
  for (int k = 0; k < 4; ++k) {
    CHECK(seq.pose_velo(k).isApprox(poses[k], 1e-9));
    CHECK(seq.time(k) == Approx(times[k]).epsilon(1e-15));
  }
  // The rotation from the quaternion, against Eigen's axis-angle of the same rotation.
  write_text(d / "one.tum", "5 1 2 3 0 0 0.7071067811865476 0.7071067811865476\n");
  const auto one = io::read_trajectory(d / "one.tum", "tum");
  CHECK(one.poses[0].linear().isApprox(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix(), 1e-12));
  CHECK(one.poses[0].translation().isApprox(Eigen::Vector3d(1, 2, 3)));
}

TEST_CASE("PCD and PLY scans are read by field name, with any datatype, intensity and per-point time",
          "[scan_folder]") {
  TempDir d;
  std::mt19937 rng(5);
  fs::create_directories(d / "scans");
  const PointCloud a = random_cloud(rng, 300), b = random_cloud(rng, 200);
  std::vector<std::uint32_t> ta(a.size()), tb(b.size());
  for (std::size_t i = 0; i < ta.size(); ++i) ta[i] = std::uint32_t(1000000 + 250000 * i);  // 0.25 ms apart
  for (std::size_t i = 0; i < tb.size(); ++i) tb[i] = std::uint32_t(7 * i);
  write_foreign_pcd(d / "scans/0001.pcd", a, ta, true);
  write_foreign_pcd(d / "scans/0002.pcd", b, tb, false);  // ASCII
  const auto src = io::open_scan_folder(d / "scans");
  CHECK(src.has_point_times);
  const auto seq = io::KittiSequence::from_source(src);
  CHECK(seq.needs_deskew());  // auto: scans with per-point times are raw sweeps
  const auto s0 = seq.read_scan(0);
  REQUIRE(s0.points.size() == a.size());
  REQUIRE(s0.point_times.size() == a.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    CHECK(s0.points[i].x == a[i].x);  // float -> double -> float is exact
    CHECK(s0.points[i].z == a[i].z);
    CHECK(s0.points[i].intensity == float(i % 256));
    CHECK(s0.point_times[i] == Approx(1e-3 + 0.25e-3 * double(i)).margin(1e-9));  // ns offsets, as seconds
  }
  const auto s1 = seq.read_scan(1);
  REQUIRE(s1.points.size() == b.size());
  CHECK(s1.points[17].y == Approx(b[17].y).epsilon(1e-6));  // ASCII keeps about 8 digits
  // A PLY through PCL's writer, x y z only: intensity reads as 0.
  pcl::PointCloud<pcl::PointXYZ> xyz;
  for (const auto& p : b) xyz.push_back({p.x, p.y, p.z});
  fs::create_directories(d / "ply");
  REQUIRE(pcl::io::savePLYFileBinary((d / "ply/a.ply").string(), xyz) == 0);
  const auto raw = io::read_point_cloud_scan(d / "ply/a.ply");
  REQUIRE(raw.points.size() == b.size());
  CHECK(raw.no_intensity);
  CHECK(raw.point_times.empty());
  CHECK(raw.points[3].x == b[3].x);
  // Our own writer round-trips points and times bit for bit.
  io::write_pcd_scan(d / "ours.pcd", s0.points, s0.point_times);
  const auto back = io::read_point_cloud_scan(d / "ours.pcd");
  REQUIRE(back.points.size() == s0.points.size());
  CHECK(std::memcmp(back.points.data(), s0.points.data(), s0.points.size() * 16) == 0);
  CHECK(back.point_times == s0.point_times);
}

TEST_CASE("per-point times de-skew a scan like the azimuth does for the same sweep", "[scan_folder]") {
  // One revolution of points on a circle; their times follow the project's azimuth convention, so
  // de-skewing with the times must equal de-skewing with the azimuth.
  TempDir d;
  PointCloud pc;
  std::vector<float> times;
  for (int i = 0; i < 360; ++i) {
    const double tau = (i + 0.5) / 360.0;                 // revolution fraction
    const double az = M_PI * (1.0 - 2.0 * tau);           // tau = 0.5 (1 - az / pi)
    pc.push_back({float(10 * std::cos(az)), float(10 * std::sin(az)), 0.5f, 0.f});
    times.push_back(float(0.1 * (tau - 0.5)));  // relative to the scan's time, the middle of the revolution
  }
  fs::create_directories(d / "scans");
  io::write_pcd_scan(d / "scans/000000.pcd", pc, times);
  io::write_pcd_scan(d / "scans/000001.pcd", pc, times);
  Pose T1 = Pose::Identity();
  T1.translation() = Eigen::Vector3d(1.0, 0.0, 0.0);
  write_text(d / "traj.txt", io::format_poses({Pose::Identity(), T1}));
  io::ScanFolderConfig fc;
  fc.trajectory = (d / "traj.txt").string();
  const auto seq = io::KittiSequence::from_source(io::open_scan_folder(d / "scans", fc));
  REQUIRE(seq.needs_deskew());
  const auto by_times = seq.read_scan_deskewed(0, false);
  // The same points as a .bin scan (no times): de-skewed from their azimuth.
  fs::create_directories(d / "bins");
  io::write_file_atomic(d / "bins/000000.bin", pc.data(), pc.size() * 16);
  io::write_file_atomic(d / "bins/000001.bin", pc.data(), pc.size() * 16);
  io::KittiReaderConfig rc;
  rc.motion_compensated = "no";
  const auto bins = io::KittiSequence::from_source(io::open_scan_folder(d / "bins", fc), rc);
  const auto by_azimuth = bins.read_scan_deskewed(0, false);
  REQUIRE(by_times.points.size() == by_azimuth.points.size());
  double worst = 0, moved = 0;
  for (std::size_t i = 0; i < pc.size(); ++i) {
    worst = std::max(worst, double(std::abs(by_times.points[i].x - by_azimuth.points[i].x)));
    moved = std::max(moved, double(std::abs(by_times.points[i].x - pc[i].x)));
  }
  CHECK(moved > 0.4);    // de-skewing moved the points (1 m a revolution: up to 0.5 m)
  CHECK(worst < 1e-4);   // the same fractions, up to float rounding
}

TEST_CASE("a folder's bad inputs are refused at open, naming the file", "[scan_folder]") {
  TempDir d;
  std::mt19937 rng(9);
  fs::create_directories(d / "scans");
  for (int k = 0; k < 3; ++k) {
    const PointCloud pc = random_cloud(rng, 10);
    io::write_file_atomic(d / ("scans/" + io::frame_name(std::size_t(k)) + ".bin"), pc.data(), pc.size() * 16);
  }
  write_text(d / "two.txt", io::format_poses({Pose::Identity(), Pose::Identity()}));
  io::ScanFolderConfig fc;
  fc.trajectory = (d / "two.txt").string();
  CHECK_THAT(error_of([&] { io::open_scan_folder(d / "scans", fc); }),
             Contains("two.txt: 2 poses for the 3 scans"));
  write_text(d / "times.txt", "0\n0.1\n0.1\n");
  fc = {};
  fc.times = (d / "times.txt").string();
  CHECK_THAT(error_of([&] { io::KittiSequence::from_source(io::open_scan_folder(d / "scans", fc)); }),
             Contains("times.txt:3: time 0.1 s is not after line 2's 0.1 s: times must increase"));
  CHECK_THAT(error_of([&] { io::open_scan_folder(d / "nope"); }), Contains("nope: no such folder"));
  fs::create_directories(d / "empty");
  CHECK_THAT(error_of([&] { io::open_scan_folder(d / "empty"); }), Contains("no scan files"));
  // A folder with a scan's name.
  fs::create_directories(d / "scans/000009.bin");
  CHECK_THAT(error_of([&] { io::open_scan_folder(d / "scans"); }),
             Contains("000009.bin: has a scan's extension but is not a regular file"));
  fs::remove(d / "scans/000009.bin");
  // A truncated .bin.
  write_text(d / "scans/000003.bin", std::string(17, 'x'));
  CHECK_THAT(error_of([&] { io::open_scan_folder(d / "scans"); }),
             Contains("000003.bin: size 17 bytes is not a multiple of 16"));
  // A 0-byte scan is counted and reads empty.
  write_text(d / "scans/000003.bin", "");
  const auto seq = io::KittiSequence::from_source(io::open_scan_folder(d / "scans"));
  CHECK(seq.scan_problems().empty_files == 1);
  CHECK(seq.read_scan(3).points.empty());
  // A truncated PCD is an error naming it when the folder is opened, before any scan is read.
  write_text(d / "scans/000004.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 10\n"
                                     "HEIGHT 1\nPOINTS 10\nDATA binary\nxx");
  CHECK_THAT(error_of([&] { io::open_scan_folder(d / "scans"); }),
             Contains("000004.pcd: corrupt pcd file: 2 bytes of point data for 10 points of 12 bytes"));
  // A PCD without x: at open; one that loses its x after open: when it is read.
  write_text(d / "scans/000004.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\n"
                                     "HEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3\n");
  const auto with_pcd = io::KittiSequence::from_source(io::open_scan_folder(d / "scans"));
  write_text(d / "scans/000004.pcd", "VERSION 0.7\nFIELDS a y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\n"
                                     "HEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3\n");
  CHECK_THAT(error_of([&] { with_pcd.read_scan(4); }), Contains("000004.pcd: corrupt pcd file: no field 'x' (needs x, y, z)"));
  CHECK_THAT(error_of([&] { io::open_scan_folder(d / "scans"); }),
             Contains("000004.pcd: corrupt pcd file: no field 'x' (needs x, y, z)"));
  fs::remove(d / "scans/000004.pcd");
  // Unreadable permissions: only meaningful when not root (root reads anything).
  if (::geteuid() != 0) {
    fs::permissions(d / "scans/000001.bin", fs::perms::none);
    CHECK_THAT(error_of([&] { io::open_scan_folder(d / "scans"); }), Contains("000001.bin: cannot open"));
    fs::permissions(d / "scans/000001.bin", fs::perms::owner_read | fs::perms::owner_write);
  } else {
    WARN("running as root: the unreadable-file case cannot be made here");
  }
}

TEST_CASE("trajectory files: errors name the file and line", "[scan_folder]") {
  TempDir d;
  write_text(d / "a.txt", "1 0 0 0 0 1 0 0 0 0 1 0\n1 2 3\n");
  CHECK_THAT(error_of([&] { io::read_trajectory(d / "a.txt"); }), Contains("a.txt:2: expected 12 numbers"));
  write_text(d / "b.txt", "0 0 0 0 0 0 0 2\n");
  CHECK_THAT(error_of([&] { io::read_trajectory(d / "b.txt"); }), Contains("b.txt:1: the quaternion's norm is 2"));
  write_text(d / "c.txt", "1 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n");
  CHECK_THAT(error_of([&] { io::read_trajectory(d / "c.txt"); }), Contains("c.txt:2: time 1") && Contains("increase"));
  write_text(d / "e.txt", "1 2 3 4 5\n");
  CHECK_THAT(error_of([&] { io::read_trajectory(d / "e.txt"); }), Contains("e.txt:1: 5 numbers: neither KITTI"));
  write_text(d / "f.txt", "# only a comment\n");
  CHECK_THAT(error_of([&] { io::read_trajectory(d / "f.txt"); }), Contains("f.txt: no poses"));
  write_text(d / "h.txt", "1.5 0 1e30 0 0 0 0 1\n");  // found by fuzzing: TUM poses are checked like KITTI's
  CHECK_THAT(error_of([&] { io::read_trajectory(d / "h.txt"); }), Contains("h.txt:1: the pose is not a rigid transform"));
  write_text(d / "g.txt", "1 0 0 0 0 1 0 0 0 0 1 nan\n");
  CHECK_THAT(error_of([&] { io::read_trajectory(d / "g.txt"); }), Contains("g.txt:1: a value is not finite"));
}

TEST_CASE("the command line chooses one source and refuses options of another", "[scan_source]") {
  app::ScanSourceOptions o;
  CHECK_THAT(error_of([&] { app::open_scan_source(o); }), Contains("no scans given"));
  o.kitti = "/x";
  o.scans = "/y";
  CHECK_THAT(error_of([&] { app::open_scan_source(o); }), Contains("give one of --kitti, --scans and --bag"));
  o.scans.clear();
  o.topic = "/points";
  CHECK_THAT(error_of([&] { app::open_scan_source(o); }), Contains("--topic works with --bag only"));
  o = {};
  o.kitti = "/x";
  o.trajectory = "t.txt";
  CHECK_THAT(error_of([&] { app::open_scan_source(o); }), Contains("--trajectory works with --scans only"));
  o = {};
  o.bag = "/x.bag";
  CHECK_THAT(error_of([&] { app::open_scan_source(o); }), Contains("--bag needs --topic"));
  o.topic = "/points";
  o.odometry_topic = "/odom";
  o.tf_frame = "odom";
  CHECK_THAT(error_of([&] { app::open_scan_source(o); }), Contains("choose one"));
}

TEST_CASE("segmap-convert: KITTI to a PCD folder and back gives the same drive",
          "[scan_source][convert][e2e]") {
  TempDir d;
  const Drive drive = write_kitti(d / "kitti", 5, 11);
  const std::string conv = test::app_path("segmap-convert");
  auto r = test::run_command(conv + " --kitti " + (d / "kitti").string() + " --to pcd --out " + (d / "pcd").string());
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  r = test::run_command(conv + " --scans " + (d / "pcd").string() + " --trajectory " + (d / "pcd/trajectory.txt").string() +
                        " --times " + (d / "pcd/times.txt").string() + " --to kitti --out " + (d / "back").string());
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  const auto a = io::KittiSequence::open(d / "kitti", "00"), b = io::KittiSequence::open(d / "back", "00");
  REQUIRE(b.frames().size() == 5);
  for (std::size_t k = 0; k < 5; ++k) {
    const auto sa = a.read_scan(k), sb = b.read_scan(k);
    REQUIRE(sa.points.size() == sb.points.size());
    CHECK(std::memcmp(sa.points.data(), sb.points.data(), sa.points.size() * 16) == 0);
    CHECK(b.pose_velo(k).isApprox(a.pose_velo(k), 1e-12));
    CHECK(b.time(k) == Approx(a.time(k)).margin(1e-9));
  }
  // The output is checked before any work: a file where a folder should be.
  write_text(d / "file", "x");
  r = test::run_command(conv + " --kitti " + (d / "kitti").string() + " --to pcd --out " + (d / "file").string());
  CHECK(r.exit_code != 0);
  CHECK_THAT(r.output, Contains("file: not a folder"));
}
