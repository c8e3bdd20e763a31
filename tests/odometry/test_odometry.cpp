// LiDAR odometry: the voxel map against brute force, ICP against a known transform, de-skewing against
// the exact world points of a moving sensor, and whole drives through an exactly ray-cast world
// (accuracy, failures counted and coasted, determinism); the real eleven-scan KITTI stretch when its
// folder is given.

#include <catch2/catch.hpp>

#include <cmath>
#include <map>
#include <random>
#include <tuple>

#include "analytic_world.hpp"
#include "segmap/common/error.hpp"
#include "segmap/common/pose_math.hpp"
#include "segmap/io/kitti.hpp"
#include "segmap/io/scan_deskew.hpp"
#include "segmap/odometry/lidar_odometry.hpp"
#include "segmap/recognition/icp.hpp"
#include "test_support.hpp"

using namespace segmap;
using namespace segmap::odometry;
using segmap::test::AnalyticWorld;
using segmap::test::spin;

namespace {

using Vec6 = Eigen::Matrix<double, 6, 1>;

Vec6 twist(double vx, double vy, double vz, double wx, double wy, double wz) {
  Vec6 v;
  v << vx, vy, vz, wx, wy, wz;
  return v;
}

double angle_deg(const Pose& a, const Pose& b) { return rotation_angle_deg(a, b); }

Pose sensor_start() {
  Pose T = Pose::Identity();
  T.translation() = Eigen::Vector3d(0, 0, 1.8);
  return T;
}

/// Ground truth of a drive at constant speed and yaw rate (per second), `n` scans 0.1 s apart.
PoseList constant_drive(std::size_t n, const Vec6& per_second) {
  PoseList gt;
  for (std::size_t k = 0; k < n; ++k) gt.push_back(sensor_start() * se3_exp(per_second * (0.1 * double(k))));
  return gt;
}

}  // namespace

TEST_CASE("se3_exp and se3_log are inverse and move along the screw motion", "[odometry]") {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 200; ++i) {
    const double scale = i % 2 ? 1e-6 : 1.7;  // small angles take the series branches; |w| < pi
    const Vec6 xi = twist(3 * u(rng), 3 * u(rng), u(rng), scale * u(rng), scale * u(rng), scale * u(rng));
    const Pose T = se3_exp(xi);
    REQUIRE((se3_log(T) - xi).norm() < 1e-9);
    // Oracle: exp(2 xi) = exp(xi) exp(xi); the rotation is Eigen's angle-axis of w.
    REQUIRE((se3_exp(2 * xi).matrix() - (T * T).matrix()).norm() < 1e-9);
    const Eigen::Vector3d w = xi.tail<3>();
    if (w.norm() > 1e-9)
      REQUIRE((T.rotation() - Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix()).norm() < 1e-12);
  }
}

TEST_CASE("VoxelPointMap: nearest neighbour equals brute force on random clouds", "[odometry]") {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-10.0, 10.0), ud(0.05, 3.0);
  for (int cap : {255, 3}) {
    VoxelPointMap map(1.0, cap);
    std::vector<Eigen::Vector3d> pts;
    for (int i = 0; i < 6000; ++i) pts.emplace_back(u(rng), u(rng), 0.3 * u(rng));
    map.add(pts);
    const std::vector<Eigen::Vector3d> held = map.points();
    REQUIRE(held.size() == map.num_points());
    if (cap == 255) REQUIRE(held.size() == pts.size());
    if (cap == 3) REQUIRE(held.size() < pts.size());
    int found = 0;
    for (int q = 0; q < 3000; ++q) {
      const Eigen::Vector3d p(1.2 * u(rng), 1.2 * u(rng), 0.5 * u(rng));
      const double r = ud(rng);
      double best = r * r;
      bool any = false;
      for (const auto& h : held)
        if ((h - p).squaredNorm() <= best) best = (h - p).squaredNorm(), any = true;
      Eigen::Vector3d nn;
      double d2 = -1;
      const bool got = map.nearest(p, r, nn, d2);
      REQUIRE(got == any);
      if (got) {
        ++found;
        REQUIRE(d2 == best);
        REQUIRE((nn - p).squaredNorm() == best);
      }
    }
    REQUIRE(found > 1000);  // both outcomes occur
    REQUIRE(found < 3000);
  }
}

TEST_CASE("VoxelPointMap: voxels beyond the range leave, slots are reused, points per voxel are capped",
          "[odometry]") {
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-30.0, 30.0);
  VoxelPointMap map(1.0, 2);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 20000; ++i) pts.emplace_back(u(rng), u(rng), 0.0);
  map.add(pts);
  // Oracle: the first two points of every voxel, by a std::map over voxel keys.
  std::map<std::tuple<int, int, int>, std::vector<Eigen::Vector3d>> voxels;
  for (const auto& p : pts) {
    auto& v = voxels[{int(std::floor(p.x())), int(std::floor(p.y())), int(std::floor(p.z()))}];
    if (v.size() < 2) v.push_back(p);
  }
  REQUIRE(map.num_voxels() == voxels.size());
  const Eigen::Vector3d origin(5, -3, 0);
  map.remove_far(origin, 12.0);
  std::size_t kept = 0, kept_points = 0;
  for (const auto& [k, v] : voxels)
    if ((v.front() - origin).norm() <= 12.0) ++kept, kept_points += v.size();
  REQUIRE(map.num_voxels() == kept);
  REQUIRE(map.num_points() == kept_points);
  for (const auto& p : map.points()) REQUIRE((p - origin).norm() <= 12.0 + 2.0);
  const std::size_t bytes = map.memory_bytes();
  map.add(pts);  // refills the dropped voxels into the recycled slots: no growth of the point table
  REQUIRE(map.num_voxels() == voxels.size());
  REQUIRE(map.memory_bytes() <= bytes + 64 * 1024);
}

TEST_CASE("voxel_downsample keeps the first point of every voxel", "[odometry]") {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-20.0, 20.0);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 20000; ++i) pts.emplace_back(u(rng), u(rng), 0.2 * u(rng));
  const auto out = voxel_downsample(pts, 0.7);
  std::map<std::tuple<long, long, long>, Eigen::Vector3d> first;
  std::vector<Eigen::Vector3d> expect;
  for (const auto& p : pts) {
    const auto k = std::make_tuple(long(std::floor(p.x() / 0.7)), long(std::floor(p.y() / 0.7)), long(std::floor(p.z() / 0.7)));
    if (first.emplace(k, p).second) expect.push_back(p);
  }
  REQUIRE(out.size() == expect.size());
  for (std::size_t i = 0; i < out.size(); ++i) REQUIRE(out[i] == expect[i]);
}

TEST_CASE("ICP recovers a known transform of a scan against itself", "[odometry]") {
  const AnalyticWorld world = AnalyticWorld::street(60, 11);
  const Pose T = sensor_start() * se3_exp(twist(12, 0.5, 0, 0, 0, 0.1));
  const auto rev = spin(world, T, std::nullopt);
  std::vector<Eigen::Vector3d> scan;
  for (const auto& p : rev.points) scan.emplace_back(p.x, p.y, p.z);
  const auto dense = voxel_downsample(scan, 0.5), source = voxel_downsample(dense, 1.5);
  VoxelPointMap map(1.0, 20);
  std::vector<Eigen::Vector3d> world_pts;
  for (const auto& p : dense) world_pts.push_back(T * p);
  map.add(world_pts);
  for (const Vec6& err : {twist(0.6, -0.4, 0.1, 0.01, -0.008, 0.04), twist(-0.3, 0.2, -0.05, 0, 0, -0.03)}) {
    const Pose initial = T * se3_exp(err);
    for (int threads : {1, 2})
      for (int metric : {0, 1}) {
      const IcpResult r = register_scan(source, map, initial, 3.0, 0.5, 500, 1e-6, threads, metric == 1);
      REQUIRE(r.converged);
      REQUIRE((r.pose.translation() - T.translation()).norm() < 1e-3);
      REQUIRE(angle_deg(r.pose, T) < 0.01);
      // Point-to-plane leaves out the points matched where the map has no surface (edges, poles).
      REQUIRE(r.correspondences > source.size() / (metric == 1 ? 4 : 2));
    }
  }
}

TEST_CASE("De-skewing a moving sensor's revolution gives the world points in the scan pose's frame", "[odometry]") {
  const AnalyticWorld world = AnalyticWorld::street(80, 2);
  const Pose T = sensor_start() * se3_exp(twist(20, 0, 0, 0, 0, 0.05));
  // 12 m/s, 0.6 rad/s of yaw and some pitch: 1.2 m and 3.4 deg over the revolution.
  const Pose M = se3_exp(twist(1.2, 0.05, 0.02, 0.002, 0.004, 0.06));
  auto rev = spin(world, T, M);
  REQUIRE(rev.points.size() > 30000);
  // Times from the azimuth are the firing times (each return is in its own instant's frame).
  const auto tau = io::revolution_times_from_azimuth(rev.points);
  double max_dt = 0;
  for (std::size_t i = 0; i < tau.size(); ++i) max_dt = std::max(max_dt, double(std::abs(tau[i] - rev.times[i])));
  REQUIRE(max_dt < 1e-5);
  const auto error = [&](const PointCloud& pts) {
    double worst = 0;
    const Pose Ti = T.inverse();
    for (std::size_t i = 0; i < pts.size(); ++i)
      worst = std::max(worst, (Eigen::Vector3d(pts[i].x, pts[i].y, pts[i].z) - Ti * rev.world[i]).norm());
    return worst;
  };
  const double skewed = error(rev.points);
  PointCloud fixed = rev.points;
  io::deskew_scan(fixed, tau, M);
  const double deskewed = error(fixed);
  INFO("max point error: skewed " << skewed << " m, de-skewed " << deskewed << " m");
  REQUIRE(skewed > 0.5);
  REQUIRE(deskewed < 0.01);
  // Wrong sizes and non-finite inputs are errors.
  std::vector<float> short_times(tau.begin(), tau.end() - 1);
  REQUIRE_THROWS_AS(io::deskew_scan(fixed, short_times, M), InputError);
  std::vector<float> nan_times = tau;
  nan_times[7] = std::nanf("");
  REQUIRE_THROWS_AS(io::deskew_scan(fixed, nan_times, M), InputError);
}

TEST_CASE("revolution_motion scales the motion between two scans to one revolution", "[odometry]") {
  const Vec6 per_s = twist(9, 0.3, 0.1, 0.01, -0.02, 0.4);
  const Pose a = sensor_start() * se3_exp(per_s * 1.3), b = sensor_start() * se3_exp(per_s * 1.55);
  const Pose m = io::revolution_motion(a, b, 0.25);
  REQUIRE((m.matrix() - se3_exp(per_s * 0.1).matrix()).norm() < 1e-9);
  REQUIRE_THROWS_AS(io::revolution_motion(a, b, 0.0), InputError);
}

namespace {

struct DriveRun {
  PoseList estimate;
  OdometryStats stats;
};

/// Drives `gt` through `world`; undistorted scans are not de-skewed (as the reader's rule would have it).
DriveRun run_drive(const AnalyticWorld& world, const PoseList& gt, bool distorted, LidarOdometryConfig cfg,
                   int empty_at = -1) {
  if (!distorted) cfg.deskew = false;
  LidarOdometry odo(cfg, gt.front());
  for (std::size_t k = 0; k < gt.size(); ++k) {
    std::optional<Pose> M;
    if (distorted) M = k + 1 < gt.size() ? gt[k].inverse() * gt[k + 1] : gt[k - 1].inverse() * gt[k];
    auto rev = spin(world, gt[k], M);
    if (int(k) == empty_at) rev.points.clear();
    const OdometryResult r = odo.process(rev.points, 0.1 * double(k));
    REQUIRE(r.pose.matrix().allFinite());
  }
  return {odo.poses(), odo.stats()};
}

/// The worst step error from step `from` on (the first steps start from no knowledge of the velocity).
double worst_step_m(const PoseList& gt, const PoseList& est, double* worst_deg = nullptr, std::size_t from = 1) {
  double w = 0, wd = 0;
  for (std::size_t k = from; k < gt.size(); ++k) {
    const Pose dg = gt[k - 1].inverse() * gt[k], de = est[k - 1].inverse() * est[k];
    w = std::max(w, (dg.translation() - de.translation()).norm());
    wd = std::max(wd, angle_deg(dg, de));
  }
  if (worst_deg) *worst_deg = wd;
  return w;
}

}  // namespace

TEST_CASE("LidarOdometry follows a distorted drive through a ray-cast street, de-skewing it", "[odometry]") {
  const PoseList gt = constant_drive(40, twist(10, 0, 0, 0, 0, 0.08));  // 39 m, a gentle curve
  const AnalyticWorld world = AnalyticWorld::street(60, 4);
  LidarOdometryConfig cfg;
  const DriveRun on = run_drive(world, gt, true, cfg);
  double deg = 0;
  const double step = worst_step_m(gt, on.estimate, &deg, 4);
  const double end = (on.estimate.back().translation() - gt.back().translation()).norm();
  INFO("de-skewed: worst step from the 4th " << step << " m, " << deg << " deg, end point " << end << " m; "
                                             << on.stats.yaml());
  CHECK(step < 0.02);
  CHECK(deg < 0.1);
  CHECK(end < 0.2);  // 0.5 % of 39 m
  CHECK(on.stats.registered + on.stats.degenerate == gt.size() - 1);
  CHECK(on.stats.not_converged == 0);
  // The same drive without de-skewing is measurably worse: the test can tell.
  cfg.deskew = false;
  const DriveRun off = run_drive(world, gt, true, cfg);
  const double end_off = (off.estimate.back().translation() - gt.back().translation()).norm();
  INFO("skewed: end point " << end_off << " m");
  CHECK(end_off > 1.5 * end);
}

TEST_CASE("LidarOdometry: an empty scan and a featureless corridor are counted, coasted and finite", "[odometry]") {
  LidarOdometryConfig cfg;
  SECTION("an empty scan in the street") {
    const PoseList gt = constant_drive(20, twist(8, 0, 0, 0, 0, 0.0));
    const DriveRun r = run_drive(AnalyticWorld::street(40, 8), gt, false, cfg, 10);
    INFO(r.stats.yaml());
    CHECK(r.stats.too_few_points == 1);
    CHECK(r.stats.scans == gt.size());
    // Coasting at constant velocity is right here, and the drive goes on registering.
    CHECK(r.stats.registered + r.stats.degenerate == gt.size() - 2);
    CHECK((r.estimate.back().translation() - gt.back().translation()).norm() < 0.1);
  }
  SECTION("a street that becomes two flat walls: translation along them is unconstrained") {
    // Street up to x = 40 m, then endless flat walls; the sensor sees 30 m, so from x = 70 m on
    // nothing fixes the position along the walls.
    AnalyticWorld w = AnalyticWorld::street(40, 8);
    std::vector<test::Box> kept;
    for (const test::Box& b : w.boxes)
      if (b.hi.x() < 40) kept.push_back(b);
    w.boxes = kept;
    w.boxes.push_back({{40, 6, 0}, {1e5, 9, 12}});
    w.boxes.push_back({{40, -9, 0}, {1e5, -6, 12}});
    const PoseList gt = constant_drive(95, twist(10, 0, 0, 0, 0, 0));
    cfg.deskew = false;  // undistorted scans
    LidarOdometry odo(cfg, gt.front());
    std::size_t degenerate_late = 0;
    std::vector<double> late_x_error;
    for (std::size_t k = 0; k < gt.size(); ++k) {
      const auto rev = spin(w, gt[k], std::nullopt, 64, 1024, 30.0);
      const OdometryResult r = odo.process(rev.points, 0.1 * double(k));
      REQUIRE(r.pose.matrix().allFinite());
      if (gt[k].translation().x() > 72) {
        degenerate_late += r.status == OdometryStatus::kDegenerate;
        if (r.status == OdometryStatus::kDegenerate) late_x_error.push_back(r.pose.translation().x() - gt[k].translation().x());
      }
    }
    const OdometryStats& st = odo.stats();
    INFO(st.yaml());
    CHECK(degenerate_late >= 20);  // all of the 22 scans beyond 72 m but a few
    CHECK(st.min_condition < cfg.degenerate_below);
    CHECK(st.registered + st.degenerate + st.not_converged + st.too_few_points + 1 == st.scans);
    // Along the walls the pose coasts at the velocity it had: the error along them grows by the same
    // amount every scan; across them ICP holds the pose.
    REQUIRE(late_x_error.size() >= 3);
    const double rate = (late_x_error.back() - late_x_error.front()) / double(late_x_error.size() - 1);
    for (std::size_t i = 1; i < late_x_error.size(); ++i) CHECK(std::abs(late_x_error[i] - late_x_error[i - 1] - rate) < 0.01);
    for (std::size_t k = 0; k < gt.size(); ++k) {
      const Eigen::Vector3d e = odo.poses()[k].translation() - gt[k].translation();
      CHECK(std::abs(e.y()) < 0.2);
      CHECK(std::abs(e.z()) < 0.05);
    }
  }
}

TEST_CASE("LidarOdometry: the same scans give the same poses with any thread count; bad input is an error",
          "[odometry]") {
  const PoseList gt = constant_drive(8, twist(9, 0, 0, 0, 0, 0.1));
  const AnalyticWorld world = AnalyticWorld::street(30, 5);
  LidarOdometryConfig cfg;
  cfg.threads = 1;
  const DriveRun a = run_drive(world, gt, true, cfg);
  cfg.threads = 2;
  const DriveRun b = run_drive(world, gt, true, cfg);
  for (std::size_t k = 0; k < gt.size(); ++k) REQUIRE(a.estimate[k].matrix() == b.estimate[k].matrix());

  LidarOdometry odo(cfg);
  const auto rev = spin(world, gt[0], std::nullopt);
  odo.process(rev.points, 1.0);
  REQUIRE_THROWS_AS(odo.process(rev.points, 1.0), InputError);  // time does not increase
  std::vector<float> times(3, 0.5f);
  REQUIRE_THROWS_AS(odo.process(rev.points, 1.1, &times), InputError);
  LidarOdometryConfig bad;
  bad.min_range_m = 50, bad.max_range_m = 40;
  REQUIRE_THROWS_WITH(LidarOdometry(bad), Catch::Contains("'min_range_m' = 50 must be below max_range_m"));
  bad.min_range_m = 40;  // equal: no return could pass
  REQUIRE_THROWS_AS(LidarOdometry(bad), ConfigError);
  bad = {};
  bad.voxel_size_m = 0;
  REQUIRE_THROWS_AS(LidarOdometry(bad), ConfigError);
}

TEST_CASE("LidarOdometry on eleven consecutive real KITTI 00 scans agrees with the scans' own alignment",
          "[odometry][kitti]") {
  const auto dir = segmap::test::kitti_odometry_fixture("LidarOdometry on eleven consecutive real KITTI 00 scans");
  if (!dir) return;
  const auto seq = io::KittiSequence::open(*dir, "00");
  REQUIRE(seq.frames().size() == 11);
  LidarOdometryConfig cfg;
  cfg.deskew = false;  // KITTI's odometry scans are motion-compensated already
  LidarOdometry odo(cfg, seq.pose_velo(seq.frames().front()));
  std::vector<PointCloud> scans;
  for (std::size_t f : seq.frames()) {
    scans.push_back(seq.read_scan(f, false).points);
    odo.process(scans.back(), seq.time(f));
  }
  CHECK(odo.stats().registered + odo.stats().degenerate == 10);
  const PoseList& est = odo.poses();
  // The reference: each pair of consecutive scans aligned by the project's other ICP (recognition/icp.hpp,
  // point-to-point on the full-resolution scans without the ground, from the ground truth's step). The
  // ground truth's own steps disagree with what the scans show by 5-17 cm (they are longer; docs/odometry.md),
  // so the steps are held against the scans' alignment and the ground truth's are reported beside it.
  double worst_ref_t = 0, worst_ref_r = 0, worst_gt_t = 0;
  for (std::size_t k = 1; k < est.size(); ++k) {
    std::vector<Eigen::Vector3f> a, b;
    for (const auto& p : scans[k - 1])
      if (p.z > -1.3f && std::hypot(p.x, p.y) < 40.f) a.push_back(p.xyz());
    for (std::size_t i = 0; i < scans[k].size(); i += 5)
      if (scans[k][i].z > -1.3f && std::hypot(scans[k][i].x, scans[k][i].y) < 40.f) b.push_back(scans[k][i].xyz());
    const Pose dg = seq.pose_velo(k - 1).inverse() * seq.pose_velo(k), de = est[k - 1].inverse() * est[k];
    recognition::IcpConfig ic;
    ic.max_iterations = 100;
    ic.max_correspondence_m = 0.5;
    const Pose ref = recognition::icp_point_to_point(b, a, dg, ic).T;
    const double rt = (ref.translation() - de.translation()).norm(), rr = angle_deg(ref, de);
    const double gt_t = (dg.translation() - de.translation()).norm();
    WARN("KITTI 00 step " << k << ": against the scans' alignment " << rt * 100 << " cm, " << rr
                          << " deg; against the ground truth " << gt_t * 100 << " cm, " << angle_deg(dg, de)
                          << " deg (the ground truth against the scans' alignment: "
                          << (dg.translation() - ref.translation()).norm() * 100 << " cm)");
    worst_ref_t = std::max(worst_ref_t, rt), worst_ref_r = std::max(worst_ref_r, rr), worst_gt_t = std::max(worst_gt_t, gt_t);
  }
  CHECK(worst_ref_t < 0.03);
  CHECK(worst_ref_r < 0.25);
  CHECK(worst_gt_t < 0.25);
}

TEST_CASE("LidarOdometry: de-skew retries follow an abrupt change of motion", "[odometry]") {
  // 10 m/s straight, then at once a 0.6 rad/s turn (a yaw rate no car reaches in a tenth of a second, but
  // a sensor on a robot arm or a jolt does): the constant-velocity prediction de-skews the first turning
  // scans wrongly; with retries they are de-skewed again with the registered motion.
  const AnalyticWorld world = AnalyticWorld::street(60, 6);
  PoseList gt;
  Pose T = sensor_start();
  for (int k = 0; k < 30; ++k) {
    gt.push_back(T);
    T = T * se3_exp(twist(1.0, 0, 0, 0, 0, k < 15 ? 0.0 : 0.06));
  }
  LidarOdometryConfig cfg;
  const auto worst_after_change = [&](int retries, std::size_t* count) {
    cfg.deskew_retries = retries;
    const DriveRun r = run_drive(world, gt, true, cfg);
    *count = r.stats.deskew_retries;
    double w = 0;
    for (std::size_t k = 15; k < gt.size(); ++k) {
      const Pose dg = gt[k - 1].inverse() * gt[k], de = r.estimate[k - 1].inverse() * r.estimate[k];
      w = std::max(w, (dg.translation() - de.translation()).norm());
    }
    return w;
  };
  std::size_t none = 0, some = 0;
  const double without = worst_after_change(0, &none), with = worst_after_change(2, &some);
  INFO("worst step after the change: " << without << " m without retries, " << with << " m with " << some);
  CHECK(none == 0);
  CHECK(some > 0);
  CHECK(with < 0.5 * without);
}
