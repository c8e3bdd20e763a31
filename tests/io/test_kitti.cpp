// KITTI reader/writer: round trips on generated data and every bad-input case.

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <random>

#include <unistd.h>

#include <catch2/catch.hpp>

#include "segmap/common/error.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/io/kitti.hpp"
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

// A small labelled sequence "07" with frames {0,1,2,5} and 8 poses and times.
struct Generated {
  TempDir dir{"segmap-kitti"};
  io::Calibration calib;
  PoseList poses;
  std::vector<double> times;
  std::vector<std::size_t> frames{0, 1, 2, 5};
  std::vector<PointCloud> clouds;
  std::vector<std::vector<PointLabel>> labels;

  Generated() {
    std::mt19937 rng(7);
    calib.Tr = random_pose(rng);
    std::array<Eigen::Matrix<double, 3, 4>, 4> P;
    for (auto& m : P) m = random_pose(rng).matrix().topRows<3>();
    calib.P = P;
    for (int i = 0; i < 8; ++i) {
      poses.push_back(random_pose(rng));
      times.push_back(0.1037 * i);
    }
    io::KittiWriter w(dir.path(), "07");
    w.write_calibration(calib);
    w.write_poses(poses);
    w.write_times(times);
    for (std::size_t f : frames) {
      clouds.push_back(random_cloud(rng, 100 + 37 * f));
      std::vector<PointLabel> l(clouds.back().size());
      for (std::size_t i = 0; i < l.size(); ++i)
        l[i] = {static_cast<std::uint16_t>(i % 260), static_cast<std::uint16_t>(f * 1000 + i)};
      labels.push_back(l);
      w.write_scan(f, clouds.back());
      w.write_labels(f, l);
    }
  }
  fs::path seq() const { return dir.path() / "sequences" / "07"; }
};


}  // namespace

TEST_CASE("KITTI writer and reader round-trip scans, labels, poses, times and calibration", "[io]") {
  Generated g;
  const auto seq = io::KittiSequence::open(g.dir.path(), "07");
  REQUIRE(seq.frames() == g.frames);
  REQUIRE(seq.num_poses() == g.poses.size());
  REQUIRE(seq.has_times());
  REQUIRE(seq.has_labels());
  REQUIRE(seq.calibration().P.has_value());
  CHECK(seq.calibration().Tr.matrix().isApprox(g.calib.Tr.matrix(), 1e-15));
  for (int i = 0; i < 4; ++i) CHECK((*seq.calibration().P)[i].isApprox((*g.calib.P)[i], 1e-15));
  for (std::size_t i = 0; i < g.poses.size(); ++i) {
    CHECK(seq.pose_cam0(i).matrix().isApprox(g.poses[i].matrix(), 1e-15));
    CHECK(seq.time(i) == Approx(g.times[i]).epsilon(1e-6));
  }
  for (std::size_t k = 0; k < g.frames.size(); ++k) {
    const auto scan = seq.read_scan(g.frames[k]);
    REQUIRE(scan.points.size() == g.clouds[k].size());
    REQUIRE(scan.labels.size() == g.labels[k].size());
    CHECK(scan.dropped_nonfinite == 0);
    for (std::size_t i = 0; i < scan.points.size(); ++i) {
      CHECK(std::memcmp(&scan.points[i], &g.clouds[k][i], sizeof(PointXYZI)) == 0);
      CHECK(scan.labels[i].encode() == g.labels[k][i].encode());
    }
  }
}

TEST_CASE("velodyne pose is inv(Tr) * P * Tr and converts back", "[io]") {
  std::mt19937 rng(3);
  const Pose Tr = random_pose(rng), P = random_pose(rng);
  const Pose T = io::velo_pose_from_cam0(P, Tr);
  CHECK(T.matrix().isApprox((Tr.inverse() * P * Tr).matrix(), 1e-12));
  CHECK(io::cam0_pose_from_velo(T, Tr).matrix().isApprox(P.matrix(), 1e-12));
  // A point seen in the velodyne frame lands where cam0's pose puts it, expressed in cam0's world.
  const Eigen::Vector3d p_velo(3, -2, 1);
  const Eigen::Vector3d via_cam = P * (Tr * p_velo);
  CHECK((Tr * (T * p_velo)).isApprox(via_cam, 1e-9));
}

TEST_CASE("calib.txt with only Tr is accepted, without Tr it is an error naming the file", "[io]") {
  Generated g;
  const std::string tr_line =
      "Tr: 4.276802385584e-04 -9.999672484946e-01 -8.084491683471e-03 -1.198459927713e-02 "
      "-7.210626507497e-03 8.081198471645e-03 -9.999413164504e-01 -5.403984729748e-02 "
      "9.999738645903e-01 4.859485810390e-04 -7.206933692422e-03 -2.921968648686e-01\n";
  write_text(g.seq() / "calib.txt", tr_line);
  const auto seq = io::KittiSequence::open(g.dir.path(), "07");
  CHECK_FALSE(seq.calibration().P.has_value());
  CHECK(seq.calibration().Tr.matrix()(0, 1) == Approx(-9.999672484946e-01));

  write_text(g.seq() / "calib.txt", "P0: 1 0 0 0 0 1 0 0 0 0 1 0\n");
  CHECK_THROWS_WITH(io::KittiSequence::open(g.dir.path(), "07"),
                    Contains("calib.txt") && Contains("no 'Tr:'"));
  write_text(g.seq() / "calib.txt", "Tr: 1 0 0 0 0 1 0 0 0 0 1\n");
  CHECK_THROWS_WITH(io::KittiSequence::open(g.dir.path(), "07"),
                    Contains("calib.txt:1") && Contains("12 numbers, found 11"));
  write_text(g.seq() / "calib.txt", "Tr: 0 -1 0 0 0 0 -1 0 1 0 0 0\nP0: 1 0 0 0 0 1 0 0 0 0 1 0\n");
  CHECK_NOTHROW(io::KittiSequence::open(g.dir.path(), "07"));
  write_text(g.seq() / "calib.txt", "Tr: 0 -1000 0 0 0 0 -1000 0 1000 0 0 0\n");  // millimetres
  CHECK_THROWS_WITH(io::KittiSequence::open(g.dir.path(), "07"),
                    Contains("calib.txt:1: Tr is not a rigid transform") && Contains("is not a rotation"));
}

TEST_CASE("a scan whose size is not a multiple of 16 is an error naming the file", "[io]") {
  Generated g;
  const fs::path bin = g.seq() / "velodyne" / "000002.bin";
  fs::resize_file(bin, fs::file_size(bin) - 5);
  CHECK_THROWS_AS(io::KittiSequence::open(g.dir.path(), "07"), InputError);
  CHECK_THROWS_WITH(io::KittiSequence::open(g.dir.path(), "07"),
                    Contains("000002.bin") && Contains("not a multiple of 16"));
  CHECK_THROWS_WITH(io::read_velodyne_bin(bin), Contains("000002.bin") && Contains("byte"));
}

TEST_CASE("a label file whose count differs from its scan is an error naming both files", "[io]") {
  Generated g;
  const fs::path label = g.seq() / "labels" / "000001.label";
  const auto size = fs::file_size(label);
  // Checked at open, before any scan is read.
  fs::resize_file(label, size - 8);
  CHECK_THROWS_WITH(io::KittiSequence::open(g.dir.path(), "07"),
                    Contains("000001.label") && Contains("000001.bin") && Contains("labels for the"));
  fs::resize_file(label, size - 9);
  CHECK_THROWS_WITH(io::KittiSequence::open(g.dir.path(), "07"), Contains("000001.label") && Contains("multiple of 4"));
  // A label file that changes after open: read_scan names both files.
  fs::resize_file(label, size);
  const auto seq = io::KittiSequence::open(g.dir.path(), "07");
  fs::resize_file(label, size - 8);
  CHECK_THROWS_WITH(seq.read_scan(1), Contains("000001.label") && Contains("000001.bin") && Contains("labels for the"));
  CHECK_NOTHROW(seq.read_scan(1, /*with_labels=*/false));
  // A label file that is a folder.
  fs::remove(label);
  fs::create_directories(label);
  CHECK_THROWS_WITH(io::KittiSequence::open(g.dir.path(), "07"), Contains("000001.label") && Contains("not a regular file"));
}

TEST_CASE("poses: a malformed line names file and line, too few poses is an error", "[io]") {
  Generated g;
  const fs::path poses = g.dir.path() / "poses" / "07.txt";
  auto text = io::format_poses(g.poses);
  std::string bad = text;
  auto third = bad.find('\n', bad.find('\n') + 1) + 1;  // start of line 3
  bad.replace(third, bad.find(' ', third) - third, "1.0x");
  write_text(poses, bad);
  CHECK_THROWS_WITH(io::KittiSequence::open(g.dir.path(), "07"),
                    Contains("07.txt:3") && Contains("'1.0x' is not a number"));

  std::string short_line = text;
  short_line.replace(third, short_line.find('\n', third) - third, "1 0 0 0 0 1 0 0 0 0 1");
  write_text(poses, short_line);
  CHECK_THROWS_WITH(io::KittiSequence::open(g.dir.path(), "07"),
                    Contains("07.txt:3") && Contains("expected 12 numbers"));

  // Frame 5 exists, so 5 poses (frames 0..4) are too few.
  PoseList five(g.poses.begin(), g.poses.begin() + 5);
  io::write_poses_file(poses, five);
  CHECK_THROWS_WITH(io::KittiSequence::open(g.dir.path(), "07"),
                    Contains("07.txt") && Contains("has 5 poses") && Contains("000005"));
  // Exactly 6 is enough: an extract may hold fewer scans than poses, never the reverse.
  PoseList six(g.poses.begin(), g.poses.begin() + 6);
  io::write_poses_file(poses, six);
  CHECK_NOTHROW(io::KittiSequence::open(g.dir.path(), "07"));

  // A line that parses but is no rigid transform: scaled, all zeros, a reflection, an overflowed translation.
  for (const auto& [row, why] : std::vector<std::pair<std::string, std::string>>{
           {"2 0 0 0 0 2 0 0 0 0 2 0", "is not a rotation"},
           {"0 0 0 0 0 0 0 0 0 0 0 0", "is not a rotation"},
           {"-1 0 0 0 0 1 0 0 0 0 1 0", "reflection"},
           {"1 0 0 1e30 0 1 0 0 0 0 1 0", "not plausible"}}) {
    std::string wrong = text;
    wrong.replace(third, wrong.find('\n', third) - third, row);
    write_text(poses, wrong);
    CHECK_THROWS_WITH(io::KittiSequence::open(g.dir.path(), "07"),
                      Contains("07.txt:3: the pose is not a rigid transform") && Contains(why));
  }
  // Printed with KITTI's 7 digits, a rotation passes.
  {
    std::string rounded = text;
    rounded.replace(third, rounded.find('\n', third) - third,
                    "9.999978e-01 5.272628e-04 -2.066935e-03 -4.690294e-02 -5.296506e-04 9.999992e-01 "
                    "-1.154865e-03 -2.839928e-02 2.066324e-03 1.155958e-03 9.999971e-01 8.586941e-01");
    write_text(poses, rounded);
    CHECK_NOTHROW(io::KittiSequence::open(g.dir.path(), "07"));
  }
  io::write_poses_file(poses, six);

  write_text(g.seq() / "times.txt", "0.0\n0.1\n");
  CHECK_THROWS_WITH(io::KittiSequence::open(g.dir.path(), "07"), Contains("times.txt") && Contains("000005"));
  write_text(g.seq() / "times.txt", "0.0\nnan\n");
  CHECK_THROWS_WITH(io::KittiSequence::open(g.dir.path(), "07"), Contains("times.txt:2"));
}

TEST_CASE("a poses file given in the config replaces the default one, a missing one is an error", "[io]") {
  Generated g;
  PoseList shifted = g.poses;
  for (auto& P : shifted) P.translation().x() += 1.0;
  io::write_poses_file(g.dir.path() / "odometry" / "07.txt", shifted);
  io::KittiReaderConfig cfg;
  cfg.poses_file = (g.dir.path() / "odometry" / "07.txt").string();
  const auto seq = io::KittiSequence::open(g.dir.path(), "07", cfg);
  CHECK(seq.pose_cam0(3).translation().x() == Approx(g.poses[3].translation().x() + 1.0));
  cfg.poses_file = (g.dir.path() / "nope.txt").string();
  CHECK_THROWS_WITH(io::KittiSequence::open(g.dir.path(), "07", cfg), Contains("nope.txt"));
}

TEST_CASE("non-finite points are dropped with their labels and counted with the first byte offset", "[io]") {
  Generated g;
  PointCloud pc = g.clouds[0];
  pc[3].x = std::numeric_limits<float>::quiet_NaN();
  pc[10].z = std::numeric_limits<float>::infinity();
  io::KittiWriter(g.dir.path(), "07").write_scan(0, pc);
  const auto seq = io::KittiSequence::open(g.dir.path(), "07");
  const auto scan = seq.read_scan(0);
  CHECK(scan.dropped_nonfinite == 2);
  CHECK(scan.first_nonfinite_offset == 3 * 16);
  CHECK(scan.records_in_file == pc.size());
  REQUIRE(scan.points.size() == pc.size() - 2);
  REQUIRE(scan.labels.size() == pc.size() - 2);
  CHECK(scan.labels[3].encode() == g.labels[0][4].encode());  // labels stay aligned
  CHECK(scan.labels[9].encode() == g.labels[0][11].encode());

  io::KittiReaderConfig strict;
  strict.drop_nonfinite = false;
  const auto strict_seq = io::KittiSequence::open(g.dir.path(), "07", strict);
  CHECK_THROWS_WITH(strict_seq.read_scan(0), Contains("000000.bin") && Contains("byte offset 48"));
}

TEST_CASE("0-byte and all-NaN scans are read as empty and counted per sequence, naming a file", "[io]") {
  Generated g;
  PointCloud nan_cloud = g.clouds[2];
  for (auto& p : nan_cloud) p.y = std::numeric_limits<float>::quiet_NaN();
  io::KittiWriter w(g.dir.path(), "07");
  w.write_scan(2, nan_cloud);
  PointCloud one_nan = g.clouds[3];  // frame 5
  one_nan[0].z = std::numeric_limits<float>::quiet_NaN();
  w.write_scan(5, one_nan);
  write_text(g.seq() / "velodyne" / "000003.bin", "");
  fs::remove_all(g.seq() / "labels");
  const auto seq = io::KittiSequence::open(g.dir.path(), "07");
  CHECK(seq.scan_problems().empty_files == 1);  // known at open, before any read
  CHECK_FALSE(seq.scan_problems().all_nonfinite);
  const auto copy = seq;  // copies share the counts (apps pass sequences around)
  for (std::size_t f : seq.frames()) (void)copy.read_scan(f);
  CHECK(seq.read_scan(3).points.empty());
  const io::ScanProblems p = seq.scan_problems();
  CHECK(p.empty_files == 1);
  CHECK(p.all_nonfinite == 1);
  CHECK(p.scans_with_nonfinite == 2);
  CHECK(p.nonfinite_points == nan_cloud.size() + 1);
  CHECK_THAT(p.first_empty, Contains("000003.bin"));
  CHECK_THAT(p.first_all_nonfinite, Contains("000002.bin"));
  REQUIRE(p.messages().size() == 3);
  CHECK_THAT(p.messages()[0], Contains("1 scan file(s) are empty") && Contains("000003.bin"));
  CHECK_THAT(p.messages()[1], Contains("no finite return") && Contains("000002.bin"));
  CHECK_THAT(p.yaml(), Contains("empty_files: 1, all_nonfinite_scans: 1, scans_with_nonfinite: 2"));
  // A clean sequence reports nothing.
  Generated clean;
  const auto c = io::KittiSequence::open(clean.dir.path(), "07");
  for (std::size_t f : c.frames()) (void)c.read_scan(f);
  CHECK_FALSE(c.scan_problems().any());
  CHECK(c.scan_problems().messages().empty());
}

TEST_CASE("missing folders and empty sequences are clear errors", "[io]") {
  Generated g;
  CHECK_THROWS_WITH(io::KittiSequence::open(g.dir.path(), "99"), Contains("99/velodyne") && Contains("no such folder"));
  CHECK_THROWS_WITH(io::KittiSequence::open(g.dir.path() / "sequences", "07"), Contains("did you pass the 'sequences' folder"));
  fs::create_directories(g.dir.path() / "sequences" / "08" / "velodyne");
  CHECK_THROWS_WITH(io::KittiSequence::open(g.dir.path(), "08"), Contains("no NNNNNN.bin scans"));
  const auto seq = io::KittiSequence::open(g.dir.path(), "07");
  CHECK_THROWS_WITH(seq.pose_cam0(100), Contains("no pose for frame 100"));
}

TEST_CASE("without poses and times a sequence still opens, times default to 10 Hz", "[io]") {
  Generated g;
  fs::remove(g.dir.path() / "poses" / "07.txt");
  fs::remove(g.seq() / "times.txt");
  const auto seq = io::KittiSequence::open(g.dir.path(), "07");
  CHECK_FALSE(seq.has_poses());
  CHECK_FALSE(seq.has_times());
  CHECK(seq.time(5) == Approx(0.5));
  CHECK_THROWS_AS(seq.pose_velo(0), InputError);
}

TEST_CASE("atomic writes leave no temporary file and fail cleanly on an unwritable path", "[io]") {
  TempDir d;
  io::write_file_atomic(d / "a/b/c.txt", std::string_view("hello"));
  CHECK(io::read_file(d / "a/b/c.txt") == "hello");
  CHECK_FALSE(fs::exists(io::temporary_path_for(d / "a/b/c.txt")));
  write_text(d / "blocker", "x");  // a file where a folder is needed
  CHECK_THROWS_AS(io::write_file_atomic(d / "blocker/x.txt", std::string_view("y")), OutputError);
  // An existing folder where the file should go: the real reason, and no temporary left behind.
  fs::create_directories(d / "out.csv");
  CHECK_THROWS_WITH(io::write_file_atomic(d / "out.csv", std::string_view("y")),
                    Catch::Contains("out.csv: cannot rename the temporary file into place: it is an existing folder"));
  CHECK_FALSE(fs::exists(io::temporary_path_for(d / "out.csv")));
}

TEST_CASE("the first write into a folder removes the temporaries of killed writers, and only those", "[io]") {
  TempDir d;
  fs::create_directories(d / "run");
  // pid 999999999 is above any Linux pid_max (4194304): its writer cannot be running.
  write_text(d / "run/model.pt.tmp-999999999", "half a model");
  fs::create_directories(d / "run/epoch-0003.tmp-999999998");
  write_text(d / "run/epoch-0003.tmp-999999998/model.pt", "half");
  const std::string live = "run/metrics.csv.tmp-" + std::to_string(::getppid());  // a running process
  write_text(d / live, "being written");
  write_text(d / "run/notes.tmp-draft", "not ours");
  write_text(d / "run/.tmp-5", "not ours either");
  io::write_file_atomic(d / "run/summary.md", std::string_view("done"));
  CHECK_FALSE(fs::exists(d / "run/model.pt.tmp-999999999"));
  CHECK_FALSE(fs::exists(d / "run/epoch-0003.tmp-999999998"));
  CHECK(fs::exists(d / live));
  CHECK(fs::exists(d / "run/notes.tmp-draft"));
  CHECK(fs::exists(d / "run/.tmp-5"));
  CHECK(io::read_file(d / "run/summary.md") == "done");
}
