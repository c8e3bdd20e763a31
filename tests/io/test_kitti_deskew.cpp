// Motion compensation in the KITTI reader: which sequences need de-skewing (motion_compensated and
// the segmap-simulate run stamp), the revolution motion from a sequence's poses, and read_scan_deskewed.

#include <cmath>

#include <catch2/catch.hpp>

#include "segmap/common/error.hpp"
#include "segmap/common/pose_math.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/io/kitti.hpp"
#include "segmap/io/scan_deskew.hpp"
#include "test_support.hpp"

using namespace segmap;
using Catch::Matchers::Contains;
using segmap::test::TempDir;
using segmap::test::write_text;
namespace fs = std::filesystem;

namespace {

using Twist = Eigen::Matrix<double, 6, 1>;

Pose some_pose(double a, const Eigen::Vector3d& t) {
  Pose T = Pose::Identity();
  T.linear() = Eigen::AngleAxisd(a, Eigen::Vector3d(0.3, -0.2, 0.9).normalized()).toRotationMatrix();
  T.translation() = t;
  return T;
}

// A sequence "00" of `n` poses on a constant-velocity trajectory, T_k = T0 exp(k xi) (velodyne poses,
// written in the cam0 convention), times t0 + k dt, and scans at `frames`.
struct ConstantVelocity {
  TempDir dir{"segmap-deskew"};
  io::Calibration calib;
  Pose T0 = some_pose(0.4, {10, -3, 1.5});
  Twist xi;
  PoseList velo;

  ConstantVelocity(std::size_t n, double dt, const std::vector<std::size_t>& frames) {
    xi << 1.1, 0.05, -0.02, 0.004, -0.002, 0.05;  // per frame: 1.1 m, about 3 deg of yaw
    calib.Tr = some_pose(1.2, {0.1, -0.05, -0.3});
    PoseList cam0;
    std::vector<double> times;
    for (std::size_t k = 0; k < n; ++k) {
      velo.push_back(T0 * se3_exp(static_cast<double>(k) * xi));
      cam0.push_back(io::cam0_pose_from_velo(velo.back(), calib.Tr));
      times.push_back(3.0 + dt * static_cast<double>(k));
    }
    io::KittiWriter w(dir.path(), "00");
    w.write_calibration(calib);
    w.write_poses(cam0);
    w.write_times(times);
    for (std::size_t f : frames) w.write_scan(f, scan());
  }
  fs::path seq() const { return dir.path() / "sequences" / "00"; }

  // Points all round the sensor (every azimuth, so every revolution fraction).
  static PointCloud scan() {
    PointCloud pc;
    for (int i = 0; i < 360; ++i) {
      const double az = (i + 0.5) * M_PI / 180.0;
      const double r = 5.0 + 20.0 * (i % 7) / 7.0;
      pc.push_back({static_cast<float>(r * std::cos(az)), static_cast<float>(r * std::sin(az)),
                    static_cast<float>(-1.0 + 0.01 * i), 0.5f});
    }
    return pc;
  }
};

io::KittiReaderConfig compensated(const std::string& value) {
  io::KittiReaderConfig c;
  c.motion_compensated = value;
  return c;
}

void write_stamp(const fs::path& seq, const std::string& text) {
  write_text(seq / io::kSimulateStampFile, text);
  write_text(seq / io::kSimulateDoneFile, text);
}

}  // namespace

TEST_CASE("the reader's motion_compensated: auto trusts real KITTI and reads segmap-simulate's stamp",
          "[io][deskew]") {
  ConstantVelocity cv(5, 0.1, {0, 1, 2});
  // A real-like folder (no run stamp): KITTI odometry's scans are motion-compensated.
  CHECK_FALSE(io::KittiSequence::open(cv.dir.path(), "00").needs_deskew());
  CHECK(io::KittiSequence::open(cv.dir.path(), "00", compensated("no")).needs_deskew());
  CHECK_FALSE(io::KittiSequence::open(cv.dir.path(), "00", compensated("yes")).needs_deskew());
  CHECK_THROWS_AS(io::KittiSequence::open(cv.dir.path(), "00", compensated("maybe")), ConfigError);

  // A segmap-simulate stamp with the sensor's distortion on; the key in another section and in a
  // comment does not count.
  const std::string head =
      "# segmap-simulate run stamp\ngenerator: 2.0\nsequence: \"00\"\nseed: 7\nworld:\n"
      "  # motion_distortion: false in a comment\n  motion_distortion: false\n  blocks_x: 2\n";
  write_stamp(cv.seq(), head +
                            "sensor:\n  beams: 64\n  # Each firing ...\n  motion_distortion: true\n"
                            "odometry:\n  translation_pct: 1\n");
  CHECK(io::simulated_motion_distortion(cv.seq() / io::kSimulateStampFile) == std::optional<bool>(true));
  CHECK(io::KittiSequence::open(cv.dir.path(), "00").needs_deskew());
  CHECK_FALSE(io::KittiSequence::open(cv.dir.path(), "00", compensated("yes")).needs_deskew());
  // Distortion off.
  write_stamp(cv.seq(), head + "sensor:\n  beams: 64\n  motion_distortion: false\n");
  CHECK_FALSE(io::KittiSequence::open(cv.dir.path(), "00").needs_deskew());
  CHECK(io::KittiSequence::open(cv.dir.path(), "00", compensated("no")).needs_deskew());
  // A stamp of a generator before the key (no distortion simulated), even with the key elsewhere.
  write_stamp(cv.seq(),
              head + "sensor:\n  beams: 64\n  ego_mask: true\noutput:\n  motion_distortion: true\n");
  CHECK(io::simulated_motion_distortion(cv.seq() / io::kSimulateStampFile) == std::nullopt);
  CHECK_FALSE(io::KittiSequence::open(cv.dir.path(), "00").needs_deskew());
  // A value that is not a boolean: an error naming the stamp and its line.
  write_stamp(cv.seq(), head + "sensor:\n  motion_distortion: sometimes\n");
  const std::string stamp = (cv.seq() / io::kSimulateStampFile).string();
  CHECK_THROWS_WITH(io::KittiSequence::open(cv.dir.path(), "00"),
                    Contains(stamp + ":10:") && Contains("'sometimes', expected true or false"));
  // An explicit setting does not read the stamp.
  CHECK_FALSE(io::KittiSequence::open(cv.dir.path(), "00", compensated("yes")).needs_deskew());
}

TEST_CASE("the revolution motion from the poses of a constant-velocity drive is the true one",
          "[io][deskew]") {
  // Scans every 0.1037 s (KITTI's times), one revolution each; poses for frames the extract lacks.
  ConstantVelocity cv(8, 0.1037, {0, 1, 4, 7});
  const auto seq = io::KittiSequence::open(cv.dir.path(), "00");
  const Pose truth = se3_exp(cv.xi);
  for (std::size_t f : {0u, 1u, 3u, 4u, 6u, 7u}) {  // one-sided at both ends, central inside
    INFO("frame " << f);
    CHECK((seq.pose_velo(f).matrix() - cv.velo[f].matrix()).norm() < 1e-9);
    CHECK((seq.revolution_motion(f).matrix() - truth.matrix()).norm() < 1e-9);
  }
  CHECK_THROWS_WITH(seq.revolution_motion(8), Contains("no pose for frame 8"));

  // A single pose: no motion is known, the identity.
  ConstantVelocity one(1, 0.1, {0});
  CHECK(io::KittiSequence::open(one.dir.path(), "00").revolution_motion(0).isApprox(Pose::Identity()));

  // Times that do not increase: an error naming times.txt and its line, when the sequence is opened.
  const std::string good_times = io::read_file(cv.seq() / "times.txt");
  write_text(cv.seq() / "times.txt", "0\n0.1\n0.2\n0.3\n0.2\n0.5\n0.6\n0.7\n");
  CHECK_THROWS_WITH(io::KittiSequence::open(cv.dir.path(), "00"),
                    Contains("times.txt:5: time 0.2 s is not after line 4's 0.3 s: times must increase"));
  write_text(cv.seq() / "times.txt", good_times);

  // Without poses the motion is unknown.
  fs::remove(cv.dir.path() / "poses" / "00.txt");
  CHECK_THROWS_WITH(io::KittiSequence::open(cv.dir.path(), "00").revolution_motion(1), Contains("00.txt"));
}

TEST_CASE("read_scan_deskewed de-skews exactly when the sequence needs it", "[io][deskew]") {
  ConstantVelocity cv(6, 0.1, {0, 2, 5});
  const PointCloud raw = ConstantVelocity::scan();
  PointCloud expected = raw;
  io::deskew_scan(expected, io::revolution_times_from_azimuth(expected), se3_exp(cv.xi));
  auto same = [](const PointCloud& a, const PointCloud& b) {
    if (a.size() != b.size()) return false;
    for (std::size_t i = 0; i < a.size(); ++i)
      if (a[i].x != b[i].x || a[i].y != b[i].y || a[i].z != b[i].z || a[i].intensity != b[i].intensity)
        return false;
    return true;
  };
  const auto as_is = io::KittiSequence::open(cv.dir.path(), "00");
  CHECK(same(as_is.read_scan_deskewed(2).points, raw));
  CHECK(
      same(as_is.read_scan_deskewed(2, se3_exp(cv.xi)).points, raw));  // compensated: the motion is not used
  const auto distorted = io::KittiSequence::open(cv.dir.path(), "00", compensated("no"));
  CHECK(same(distorted.read_scan(2).points, raw));
  const PointCloud got = distorted.read_scan_deskewed(2).points;
  REQUIRE(got.size() == expected.size());
  double worst = 0;
  for (std::size_t i = 0; i < got.size(); ++i)
    worst = std::max(worst, double((got[i].xyz() - expected[i].xyz()).norm()));
  CHECK(worst < 1e-4);  // the motion from the poses equals the true one up to the poses' printed digits
  // The motion given: another sequence's, e.g. an odometry's.
  CHECK(same(distorted.read_scan_deskewed(5, se3_exp(cv.xi)).points, expected));
  CHECK_FALSE(same(distorted.read_scan_deskewed(5, Pose::Identity()).points, expected));
  // Points ahead fire at the scan's pose and stay; the ones behind move by half the revolution's motion.
  const PointCloud at0 = distorted.read_scan_deskewed(0).points;
  CHECK((at0[0].xyz() - raw[0].xyz()).norm() < 0.05f);     // azimuth 0.5 deg: just after the pose
  CHECK((at0[179].xyz() - raw[179].xyz()).norm() > 0.5f);  // azimuth 179.5 deg: the revolution's start
}
