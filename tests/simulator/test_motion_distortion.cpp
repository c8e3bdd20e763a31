// Motion distortion (sensor.motion_distortion): every firing leaves from the sensor pose at its own
// time of the revolution. The oracle: de-skewed with the true motion (io::deskew_scan), a
// distorted scan is what the sensor sees from the scan's pose. Each de-skewed point must lie on a
// surface of the scene, at its range along the ray from the scan's pose, within 1 cm; the points
// that do not are at depth discontinuities, few; without de-skewing a quarter or more of the points miss.

#include <algorithm>
#include <cmath>
#include <limits>

#include <catch2/catch.hpp>

#include "segmap/app/yaml_config.hpp"
#include "segmap/io/scan_deskew.hpp"
#include "segmap/sim/simulator.hpp"

using namespace segmap;
using namespace segmap::sim;

namespace {

SimConfig noiseless(bool distortion) {
  auto cfg = app::load_config<SimConfig>(SEGMAP_SOURCE_DIR "/configs/sim/tiny.yaml");
  cfg.sensor.azimuth_steps = 1000;
  cfg.sensor.range_noise_m = 0;
  cfg.sensor.dropout_prob = 0;
  cfg.sensor.motion_distortion = distortion;
  cfg.output.max_scans = 400;
  return cfg;
}

struct Agreement {
  std::size_t points = 0;
  std::size_t on_surface = 0;  // a surface at the point's range (within the tolerance), seen from the pose
  std::size_t hidden = 0;      // on a surface, but behind an opaque one seen from the pose
  std::size_t off = 0;         // no surface at the point's range
  std::size_t far = 0, off_far = 0;  // points beyond 10 m, and of those the ones off
  double share(std::size_t n) const { return static_cast<double>(n) / static_cast<double>(points); }
};

// Casts a ray from the origin of T through every point (in T's frame) and finds the surface along it
// nearest to the point's range, crossing the surfaces in front (foliage, fences, or an occluder).
Agreement agreement(const Simulator& sim, const Pose& T, const PointCloud& points, double tolerance) {
  Agreement a;
  const Eigen::Vector3f o = T.translation().cast<float>();
  for (const PointXYZI& p : points) {
    const Eigen::Vector3d d = T.linear() * p.xyz().cast<double>();
    const double range = d.norm();
    const Eigen::Vector3f dir = (d / range).cast<float>();
    ++a.points;
    a.far += range > 10 ? 1 : 0;
    float t0 = 0.f;
    double best = std::numeric_limits<double>::infinity(), nearest_opaque = best;
    for (int crossing = 0; crossing < 64; ++crossing) {
      const RayHit h = sim.cast_ray(o, dir, t0, static_cast<float>(range + tolerance));
      if (h.t < 0) break;
      if (std::abs(h.t - range) < std::abs(best)) best = h.t - range;
      if (!(sim.object_of(h.layer, h.primitive).transmission > 0.f))
        nearest_opaque = std::min(nearest_opaque, double(h.t));
      t0 = h.t + 1e-3f;
    }
    if (!(std::abs(best) <= tolerance)) {
      ++a.off;
      a.off_far += range > 10 ? 1 : 0;
    } else if (nearest_opaque < range + best - tolerance) {
      ++a.hidden;
    } else {
      ++a.on_surface;
    }
  }
  return a;
}

// A frame driving straight at cruise speed and a frame in a turn (both well inside the drive).
std::pair<std::size_t, std::size_t> straight_and_turn(const Simulator& sim) {
  const Drive& d = sim.drive();
  std::size_t straight = 0, turn = 0;
  double fastest = 0, fastest_turn = 0;
  for (std::size_t k = 5; k + 5 < sim.num_scans(); ++k) {
    const double step = d.distance[k + 1] - d.distance[k];
    if (d.path.in_turn(d.arc[k])) {
      // Mid-turn: the heading changes fastest there.
      const double yaw =
          std::abs(Eigen::AngleAxisd(d.poses[k].linear().transpose() * d.poses[k + 1].linear()).angle());
      if (yaw > fastest_turn) fastest_turn = yaw, turn = k;
    } else if (step > fastest) {
      fastest = step, straight = k;
    }
  }
  return {straight, turn};
}

// The first scan whose revolution holds a turn's entry or exit (the path's curvature jumps there) in
// its middle half, where a constant-velocity de-skew errs most (at its ends, the motion is nearly constant).
std::size_t turn_entry(const Simulator& sim) {
  const Drive& d = sim.drive();
  const double quarter = 0.25 / sim.config().sensor.rate_hz;
  for (std::size_t k = 5; k + 5 < sim.num_scans(); ++k)
    if (d.path.in_turn(d.arc_at(d.times[k] - quarter)) != d.path.in_turn(d.arc_at(d.times[k] + quarter)))
      return k;
  return 0;
}

// Every point in the frame of the scan's pose, placed with the pose of its own firing.
PointCloud placed_with_firing_poses(const Simulator& sim, std::size_t k, const PointCloud& points) {
  const std::vector<float> tau = io::revolution_times_from_azimuth(points);
  const Pose Tinv = sim.drive().poses[k].inverse();
  PointCloud out = points;
  for (std::size_t i = 0; i < out.size(); ++i) {
    const Eigen::Vector3f q =
        ((Tinv * sim.firing_pose(k, tau[i])) * points[i].xyz().cast<double>()).cast<float>();
    out[i].x = q.x(), out[i].y = q.y(), out[i].z = q.z();
  }
  return out;
}

}  // namespace

TEST_CASE("simulator: a distorted scan de-skewed with the true motion is the scan seen from its pose",
          "[simulator][distortion]") {
  Simulator sim(noiseless(true), "00");
  const auto [straight, turn] = straight_and_turn(sim);
  REQUIRE(straight > 0);
  REQUIRE(turn > 0);
  ScanData s;
  for (const std::size_t k : {straight, turn}) {
    sim.make_scan(k, s);
    const Pose& T = sim.drive().poses[k];
    const Pose M = sim.revolution_motion(k);
    // The revolution's motion is the vehicle's: about 1 m at cruise speed, 0.5 m and 3 deg in a turn.
    const double moved = M.translation().norm();
    const double turned = Eigen::AngleAxisd(M.linear()).angle() * 180 / M_PI;
    CHECK(moved > 0.4);
    PointCloud deskewed = s.points;
    io::deskew_scan(deskewed, io::revolution_times_from_azimuth(deskewed), M);
    const Agreement good = agreement(sim, T, deskewed, 0.01);
    const Agreement raw = agreement(sim, T, s.points, 0.01);
    const Agreement sharp = agreement(sim, T, deskewed, 0.002);
    INFO("scan " << k << (k == turn ? " (turn)" : " (straight)") << ": moved " << moved << " m, turned "
                 << turned << " deg over the revolution; de-skewed: " << good.points << " points, "
                 << good.off << " off a surface (" << good.off_far << " beyond 10 m), " << good.hidden
                 << " hidden from the pose, " << sharp.off << " off by more than 2 mm; raw: " << raw.off
                 << " off (" << raw.off_far << " of " << raw.far << " beyond 10 m), " << raw.hidden
                 << " hidden");
    REQUIRE(good.points > 30000u);
    // Within 1 cm of the surface seen from the pose, but for the few points at depth discontinuities:
    // the moving sensor saw round an edge (hidden from the pose) or the de-skewed ray passes just off it.
    CHECK(good.share(good.off) < 0.005);
    CHECK(good.share(good.off + good.hidden) < 0.02);
    // Nearly all within 2 mm.
    CHECK(sharp.share(sharp.off) < 0.03);
    // Without de-skewing the error is far larger: a quarter of the points or more are off their surface
    // (the ground and the facades along the street stay on theirs when the vehicle drives straight).
    CHECK(raw.share(raw.off) > 0.15);
    CHECK(raw.off > 20 * good.off);
  }
  // Across a turn's entry the curvature ramps over drive.turn_transition_m, so the motion is nearly constant
  // over a revolution and a constant-velocity de-skew holds there too. With the ramp off the curvature jumps
  // from 0 to 1 / turn_radius_m within the revolution: the same de-skew leaves many points centimetres off,
  // while each point placed with the pose of its own firing is on its surface.
  for (const double transition : {8.0, 0.0}) {
    SimConfig cfg = noiseless(true);
    cfg.drive.turn_transition_m = transition;
    Simulator ramp(cfg, "00");
    const std::size_t entry = turn_entry(ramp);
    REQUIRE(entry > 0);
    ramp.make_scan(entry, s);
    const Pose& T = ramp.drive().poses[entry];
    const Agreement exact = agreement(ramp, T, placed_with_firing_poses(ramp, entry, s.points), 0.01);
    PointCloud cv = s.points;
    io::deskew_scan(cv, io::revolution_times_from_azimuth(cv), ramp.revolution_motion(entry));
    const Agreement cv10 = agreement(ramp, T, cv, 0.1), cv30 = agreement(ramp, T, cv, 0.3);
    INFO("turn_transition_m " << transition << ", scan " << entry << " (a turn's entry): placed with the firing poses "
                              << exact.off << " of " << exact.points << " off a surface by more than 1 cm, "
                              << exact.hidden << " hidden; de-skewed at constant velocity " << cv10.off
                              << " off by more than 10 cm, " << cv30.off << " by more than 30 cm");
    CHECK(exact.share(exact.off) < 0.005);
    CHECK(exact.share(exact.off + exact.hidden) < 0.02);
    if (transition > 0) CHECK(cv10.share(cv10.off) < 0.01);
    else CHECK(cv10.share(cv10.off) > 0.05);
  }
  // The oracle itself: an undistorted scan of the same instant agrees with it everywhere.
  Simulator still(noiseless(false), "00");
  for (const std::size_t k : {straight, turn}) {
    still.make_scan(k, s);
    const Agreement a = agreement(still, still.drive().poses[k], s.points, 0.002);
    INFO("undistorted scan " << k << ": " << a.off << " off, " << a.hidden << " hidden of " << a.points);
    CHECK(a.share(a.off + a.hidden) < 0.001);
  }
}

TEST_CASE("simulator: the returns of a distorted scan are fired at the time their azimuth says",
          "[simulator][distortion]") {
  // Each firing's revolution fraction follows the convention (clockwise from behind, forward at 0.5).
  const ScanPattern p(noiseless(true).sensor);
  REQUIRE(p.firing_tau.size() == 1000u);
  CHECK(p.firing_tau[0] == Approx(0.5));                   // ahead
  CHECK(p.firing_tau[250] == Approx(0.25));                // left (+y), a quarter of the revolution earlier
  CHECK(p.firing_tau[750] == Approx(0.75));                // right
  CHECK(p.firing_tau[499] == Approx(0.001).margin(1e-9));  // just left of behind: the revolution's start
  CHECK(p.firing_tau[501] == Approx(0.999).margin(1e-9));  // just right of behind: its end
  // Each point of a distorted scan is in the sensor frame of its firing: its azimuth gives back the
  // firing's time, and the revolution fractions cover the whole revolution.
  Simulator sim(noiseless(true), "00");
  ScanData s;
  sim.make_scan(100, s);
  const std::vector<float> tau = io::revolution_times_from_azimuth(s.points);
  std::size_t off_grid = 0;
  for (float t : tau) {
    // Firing times are multiples of 1/1000 of the revolution (the azimuth steps), plus float rounding.
    const double steps = static_cast<double>(t) * 1000.0;
    off_grid += std::abs(steps - std::round(steps)) > 0.02 ? 1 : 0;
  }
  CHECK(off_grid == 0u);
  CHECK(*std::min_element(tau.begin(), tau.end()) < 0.01f);
  CHECK(*std::max_element(tau.begin(), tau.end()) > 0.99f);
}

TEST_CASE("simulator: motion distortion changes the scans, not the poses", "[simulator][distortion]") {
  Simulator on(noiseless(true), "00"), off(noiseless(false), "00");
  ScanData a, b;
  on.make_scan(150, a);
  off.make_scan(150, b);
  // The poses (tau = 0.5) are the same; the drive's continuous pose at a scan's time is its pose.
  for (std::size_t k : {0u, 150u, 399u}) {
    CHECK((on.drive().poses[k].matrix() - off.drive().poses[k].matrix()).norm() == 0.0);
    CHECK((on.drive().pose_at(on.drive().times[k]).matrix() - on.drive().poses[k].matrix()).norm() == 0.0);
  }
  // The rays straight ahead (azimuth 0, y = 0) fire at the scan's pose: their returns are the same;
  // the others fire up to half a revolution earlier or later, and the scans differ.
  auto ahead = [](const ScanData& s) {
    std::vector<Eigen::Vector3f> v;
    for (const auto& p : s.points)
      if (p.y == 0.f && p.x > 0.f) v.push_back(p.xyz());
    return v;
  };
  const auto fa = ahead(a), fb = ahead(b);
  REQUIRE(fa.size() > 20u);
  REQUIRE(fa.size() == fb.size());
  for (std::size_t i = 0; i < fa.size(); ++i) CHECK(fa[i] == fb[i]);
  const bool same = a.points.size() == b.points.size() &&
                    std::equal(a.points.begin(), a.points.end(), b.points.begin(),
                               [](const PointXYZI& x, const PointXYZI& y) { return x.xyz() == y.xyz(); });
  CHECK_FALSE(same);
  // The revolution's motion is the motion between neighbouring scans, to a few millimetres.
  const Pose M = on.revolution_motion(150);
  const Pose between = on.drive().poses[149].inverse() * on.drive().poses[151];
  CHECK((M.translation() * 2 - between.translation()).norm() < 0.02);
}
