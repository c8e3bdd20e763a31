// Scans made by the simulator: they line up under their poses, their labels belong to
// the objects they hit, instance ids are stable, and the tiny preset revisits places.

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <unordered_map>

#include <Eigen/Eigenvalues>
#include <catch2/catch.hpp>

#include "segmap/app/yaml_config.hpp"
#include "segmap/io/semantic_classes.hpp"
#include "segmap/io/scan_deskew.hpp"
#include "segmap/sim/simulator.hpp"
#include "segmap/sim/traffic.hpp"

using namespace segmap;
using namespace segmap::sim;

namespace {

SimConfig tiny(int azimuth_steps) {
  auto cfg = app::load_config<SimConfig>(SEGMAP_SOURCE_DIR "/configs/sim/tiny.yaml");
  cfg.sensor.azimuth_steps = azimuth_steps;
  return cfg;
}

// Points near a query, through a hash grid of 0.5 m cells (the oracle is simple on purpose).
class Grid {
 public:
  explicit Grid(const std::vector<Eigen::Vector3d>& pts) : pts_(pts) {
    for (std::size_t i = 0; i < pts.size(); ++i) cells_[key(cell(pts[i]))].push_back(i);
  }
  std::vector<std::size_t> nearest(const Eigen::Vector3d& q, std::size_t k) const {
    std::vector<std::pair<double, std::size_t>> c;
    const Eigen::Vector3i m = cell(q);
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          auto it = cells_.find(key(m + Eigen::Vector3i(dx, dy, dz)));
          if (it == cells_.end()) continue;
          for (std::size_t i : it->second) c.push_back({(pts_[i] - q).squaredNorm(), i});
        }
    const std::size_t n = std::min(k, c.size());
    std::partial_sort(c.begin(), c.begin() + static_cast<std::ptrdiff_t>(n), c.end());
    std::vector<std::size_t> out;
    for (std::size_t i = 0; i < n; ++i) out.push_back(c[i].second);
    return out;
  }

 private:
  static Eigen::Vector3i cell(const Eigen::Vector3d& p) { return (p / 0.5).array().floor().cast<int>(); }
  static long long key(const Eigen::Vector3i& c) {
    return (static_cast<long long>(c.x()) * 73856093LL) ^ (static_cast<long long>(c.y()) * 19349663LL) ^
           (static_cast<long long>(c.z()) * 83492791LL);
  }
  const std::vector<Eigen::Vector3d>& pts_;
  std::unordered_map<long long, std::vector<std::size_t>> cells_;
};

// Median distance of b's static off-ground points within 30 m to the local plane of a's points.
double median_plane_distance(const ScanData& a, const Pose& Ta, const ScanData& b, const Pose& Tb) {
  std::vector<Eigen::Vector3d> wa;
  for (const auto& p : a.points) wa.push_back(Ta * p.xyz().cast<double>());
  Grid grid(wa);
  std::vector<double> d;
  for (std::size_t i = 0; i < b.points.size(); i += 3) {
    const auto& l = b.labels[i];
    if (is_ground(l.semantic) || is_moving(l.semantic) || b.points[i].xyz().norm() > 30.f) continue;
    const Eigen::Vector3d q = Tb * b.points[i].xyz().cast<double>();
    const auto nn = grid.nearest(q, 10);
    if (nn.size() < 6) continue;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (auto j : nn) mean += wa[j];
    mean /= static_cast<double>(nn.size());
    Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
    for (auto j : nn) C += (wa[j] - mean) * (wa[j] - mean).transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
    d.push_back(std::abs(es.eigenvectors().col(0).dot(q - mean)));
  }
  REQUIRE(d.size() > 1000u);
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  return d[d.size() / 2];
}

}  // namespace

TEST_CASE("simulator: consecutive scans overlap under their poses", "[simulator][scans]") {
  Simulator sim(tiny(2083), "00");
  REQUIRE(sim.config().sensor.motion_distortion);
  ScanData a, b;
  // Scans placed with their poses are de-skewed first (with the true motion of their revolution).
  auto deskewed = [&](std::size_t k, ScanData& s) {
    sim.make_scan(k, s);
    io::deskew_scan(s.points, io::revolution_times_from_azimuth(s.points), sim.revolution_motion(k));
  };
  for (std::size_t k : {40u, 120u, 300u}) {
    deskewed(k, a);
    deskewed(k + 1, b);
    REQUIRE(a.points.size() == a.labels.size());
    const Pose& Ta = sim.drive().poses[k];
    const Pose& Tb = sim.drive().poses[k + 1];
    const double moved = (Ta.translation() - Tb.translation()).norm();
    REQUIRE(moved > 0.3);
    const double good = median_plane_distance(a, Ta, b, Tb);
    // A pose off by 15 cm and half a degree: the test can tell.
    Pose off = Tb;
    off.translation() += Eigen::Vector3d(0.15, -0.15, 0.05);
    off.rotate(Eigen::AngleAxisd(0.5 * M_PI / 180, Eigen::Vector3d::UnitZ()));
    const double wrong = median_plane_distance(a, Ta, b, off);
    INFO("scan " << k << ": moved " << moved << " m, median point-to-plane " << good << " m (pose off by 15 cm: " << wrong << " m)");
    CHECK(good < 0.03);
    CHECK(wrong > 3 * good);
  }
}

TEST_CASE("simulator: labels name the object that was hit and instance ids are stable", "[simulator][scans]") {
  Simulator sim(tiny(600), "00");
  const auto& objects = sim.world().objects;
  std::map<std::uint16_t, const ObjectInfo*> statics;
  for (const auto& o : objects)
    if (o.instance) statics[o.instance] = &o;
  std::map<std::uint16_t, std::set<std::uint16_t>> semantics;
  std::map<std::uint16_t, Eigen::AlignedBox3d> car_extent;
  std::map<std::uint16_t, std::set<std::size_t>> seen_in;
  std::size_t outside = 0, checked = 0, unlabelled = 0;
  ScanData s;
  for (std::size_t k = 0; k < sim.num_scans(); k += 10) {
    sim.make_scan(k, s);
    REQUIRE(s.points.size() == s.labels.size());
    // Each point placed with the sensor pose of its own firing (motion distortion).
    const std::vector<float> tau = io::revolution_times_from_azimuth(s.points);
    for (std::size_t i = 0; i < s.points.size(); ++i) {
      const auto& l = s.labels[i];
      if (l.semantic == 0) ++unlabelled;
      semantics[l.instance].insert(l.semantic);
      if (l.instance == 0) continue;
      seen_in[l.instance].insert(k);
      const Eigen::Vector3d w = sim.firing_pose(k, tau[i]) * s.points[i].xyz().cast<double>();
      auto it = statics.find(l.instance);
      if (it != statics.end()) {
        ++checked;
        Eigen::AlignedBox3f box = it->second->bounds;
        box.min().array() -= 0.1f;
        box.max().array() += 0.1f;
        if (!box.contains(w.cast<float>())) ++outside;
      } else if (l.semantic == semantic_id::kCar) {
        car_extent[l.instance].extend(w);
      }
    }
  }
  CHECK(unlabelled == 0u);
  CHECK(checked > 100000u);
  CHECK(outside == 0u);
  // One semantic class per instance; ground is instance 0 and only ground.
  for (const auto& [inst, sem] : semantics) {
    INFO("instance " << inst);
    if (inst == 0) {
      for (auto c : sem) CHECK(is_ground(c));
    } else {
      CHECK(sem.size() == 1u);
    }
  }
  // A parked car's points stay within one car's size over every scan that sees it.
  REQUIRE(car_extent.size() > 10u);
  for (const auto& [inst, box] : car_extent) {
    INFO("car instance " << inst);
    CHECK(box.sizes().head<2>().norm() < 6.5);
  }
  // Objects are seen over many scans with the same id.
  std::size_t long_lived = 0;
  for (const auto& [inst, frames] : seen_in) long_lived += frames.size() >= 10 ? 1 : 0;
  CHECK(long_lived > 50u);
}

TEST_CASE("simulator: the tiny preset revisits places more than 30 s apart", "[simulator][scans]") {
  Simulator sim(tiny(400), "00");
  std::map<std::uint16_t, std::vector<double>> seen;
  std::size_t moving = 0;
  ScanData s;
  for (std::size_t k = 0; k < sim.num_scans(); k += 5) {
    sim.make_scan(k, s);
    std::set<std::uint16_t> ids;
    for (const auto& l : s.labels) {
      if (l.semantic == semantic_id::kMovingCar) ++moving;
      else if (l.instance) ids.insert(l.instance);
    }
    for (auto id : ids) seen[id].push_back(sim.drive().times[k]);
  }
  // Instances seen, then not seen for a while, then seen again more than 30 s after first.
  std::size_t revisited = 0;
  for (const auto& [id, t] : seen) {
    double max_gap = 0;
    for (std::size_t i = 1; i < t.size(); ++i) max_gap = std::max(max_gap, t[i] - t[i - 1]);
    if (t.back() - t.front() > 30.0 && max_gap > 5.0) ++revisited;
  }
  INFO(revisited << " of " << seen.size() << " instances revisited");
  CHECK(revisited >= 20u);
  CHECK(moving > 0u);
  CHECK(sim.drive().times.back() < 90.0);
}

TEST_CASE("simulator: each sequence is another drive through the same town", "[simulator][scans]") {
  auto cfg = tiny(100);
  cfg.drive.pattern = "loops";
  cfg.drive.length_m = 600;
  Simulator a(cfg, "00"), b(cfg, "01");
  CHECK(a.world().mesh.num_triangles() == b.world().mesh.num_triangles());
  CHECK(a.world().mesh.vertices == b.world().mesh.vertices);
  const double d = (a.drive().poses[50].translation() - b.drive().poses[50].translation()).norm() +
                   (a.drive().poses[20].translation() - b.drive().poses[20].translation()).norm();
  CHECK(d > 1.0);
}
