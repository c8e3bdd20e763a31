// Ray casting against analytic geometry, and the sensor's beam layout and noise.

#include <algorithm>
#include <cmath>
#include <vector>

#include <catch2/catch.hpp>

#include "segmap/sim/random.hpp"
#include "segmap/sim/ray_caster.hpp"
#include "segmap/sim/sensor.hpp"

using namespace segmap::sim;

namespace {

// Slab test in the box frame, double precision: the oracle.
bool ray_box(const Eigen::Isometry3d& T, const Eigen::Vector3d& half, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
             double& t_hit) {
  const Eigen::Vector3d lo = T.inverse() * o, ld = T.linear().transpose() * d;
  double t0 = 0, t1 = 1e30;
  for (int k = 0; k < 3; ++k) {
    if (std::abs(ld[k]) < 1e-12) {
      if (std::abs(lo[k]) > half[k]) return false;
      continue;
    }
    double a = (-half[k] - lo[k]) / ld[k], b = (half[k] - lo[k]) / ld[k];
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
  }
  if (t0 > t1) return false;
  t_hit = t0;
  return true;
}

}  // namespace

TEST_CASE("simulator: a ray against a known box returns the analytic range", "[simulator][raycast]") {
  std::vector<ObjectInfo> objects;
  const auto obj = add_object(objects, 50, 1, 0.5f);
  Mesh mesh;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translate(Eigen::Vector3d(12, 3, 0.5));
  T.rotate(Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()));
  const Eigen::Vector3d half(1.5, 2.5, 2.0);
  mesh.add_box(T, half, obj, objects);
  RayCaster rc;
  rc.set_layer(0, mesh);
  rc.commit();

  Rng rng(3);
  const int n = 4000;
  std::vector<float> dx(n), dy(n), dz(n);
  for (int i = 0; i < n; ++i) {
    // Aim around the box so that about half the rays miss.
    const Eigen::Vector3d target = T * Eigen::Vector3d(rng.uniform(-3, 3), rng.uniform(-5, 5), rng.uniform(-4, 4));
    const Eigen::Vector3d d = target.normalized();
    dx[i] = static_cast<float>(d.x());
    dy[i] = static_cast<float>(d.y());
    dz[i] = static_cast<float>(d.z());
  }
  std::vector<RayHit> hits(n);
  rc.cast(Eigen::Vector3f::Zero(), dx.data(), dy.data(), dz.data(), n, 0.f, 100.f, hits.data());
  int hit_count = 0, disagree = 0;
  double max_err = 0;
  for (int i = 0; i < n; ++i) {
    double t = 0;
    const Eigen::Vector3d d(dx[i], dy[i], dz[i]);
    const bool expect = ray_box(T, half, Eigen::Vector3d::Zero(), d.normalized(), t);
    const bool got = hits[i].t >= 0;
    // Rays grazing an edge may go either way; count them apart.
    if (expect != got) {
      ++disagree;
      continue;
    }
    if (got) {
      ++hit_count;
      max_err = std::max(max_err, std::abs(hits[i].t - t));
      CHECK(hits[i].layer == 0u);
      CHECK(hits[i].cos_incidence > 0.f);
      CHECK(hits[i].cos_incidence <= 1.0001f);
    }
  }
  CHECK(hit_count > n / 4);
  CHECK(hit_count < 3 * n / 4);
  CHECK(disagree <= 2);
  CHECK(max_err < 1e-3);
}

TEST_CASE("simulator: the nearer layer wins and is reported", "[simulator][raycast]") {
  std::vector<ObjectInfo> objects;
  const auto a = add_object(objects, 50, 1, 0.5f), b = add_object(objects, 10, 2, 0.5f);
  Mesh far, near;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(20, 0, 0);
  far.add_box(T, Eigen::Vector3d(1, 5, 5), a, objects);
  T.translation() = Eigen::Vector3d(8, 0, 0);
  near.add_box(T, Eigen::Vector3d(0.5, 1, 1), b, objects);
  RayCaster rc;
  rc.set_layer(0, far);
  rc.set_layer(2, near);
  rc.commit();
  const float dx[2] = {1, 0.9805807f}, dy[2] = {0, 0.1961161f}, dz[2] = {0, 0};  // second ray passes the small box
  RayHit h[2];
  rc.cast(Eigen::Vector3f::Zero(), dx, dy, dz, 2, 0.f, 100.f, h);
  CHECK(h[0].layer == 2u);
  CHECK(h[0].t == Approx(7.5).margin(1e-4));
  CHECK(h[1].layer == 0u);
  CHECK(h[1].t == Approx(19.0 / 0.9805807).margin(1e-3));
  // Removing the layer removes its geometry.
  rc.set_layer(2, Mesh{});
  rc.commit();
  rc.cast(Eigen::Vector3f::Zero(), dx, dy, dz, 1, 0.f, 100.f, h);
  CHECK(h[0].layer == 0u);
  CHECK(h[0].t == Approx(19.0).margin(1e-4));
}

TEST_CASE("simulator: beam elevations follow the HDL-64E model", "[simulator][sensor]") {
  SensorConfig cfg;
  const auto e = beam_elevations_deg(cfg);
  REQUIRE(e.size() == 64);
  CHECK(e.front() == Approx(2.0));
  CHECK(e.back() == Approx(-23.8));  // KITTI's lowest returns, not the spec's -24.8
  const double span = 2.0 + 23.8;
  for (std::size_t b = 1; b < e.size(); ++b) CHECK(e[b] < e[b - 1]);
  // Dense upper block (about 1/3 deg), sparser lower block (about 1/2 deg).
  CHECK(e[0] - e[1] == Approx(span * 0.385 / 31).margin(1e-9));
  CHECK(e[0] - e[1] == Approx(0.32).margin(0.01));
  CHECK(e[40] - e[41] == Approx(span * 0.596 / 31).margin(1e-9));
  CHECK(e[40] - e[41] == Approx(0.50).margin(0.01));
  cfg.layout = "uniform";
  const auto u = beam_elevations_deg(cfg);
  CHECK(u[1] - u[2] == Approx(span / 63).margin(1e-9));
}

TEST_CASE("simulator: rays of the scan pattern hit a flat ground at the model's elevations", "[simulator][sensor]") {
  SensorConfig cfg;
  cfg.azimuth_steps = 180;
  const ScanPattern p(cfg);
  REQUIRE(p.size() == 64u * 180u);
  std::vector<ObjectInfo> objects;
  const auto obj = add_object(objects, 40, 0, 0.4f);
  Mesh ground;
  const float L = 500.f, z = -1.73f;
  ground.add_quad({-L, -L, z}, {L, -L, z}, {L, L, z}, {-L, L, z}, obj, objects);
  RayCaster rc;
  rc.set_layer(0, ground);
  rc.commit();
  std::vector<RayHit> hits(p.size());
  rc.cast(Eigen::Vector3f::Zero(), p.x.data(), p.y.data(), p.z.data(), p.size(), 0.f, 120.f, hits.data());
  const auto elev = beam_elevations_deg(cfg);
  std::size_t checked = 0;
  for (std::size_t r = 0; r < p.size(); ++r) {
    const double el = elev[r % 64] * M_PI / 180;
    const double expect = el < 0 ? 1.73 / std::sin(-el) : -1;
    if (expect < 0 || expect > 120) {
      CHECK(hits[r].t < 0);
      continue;
    }
    REQUIRE(hits[r].t > 0);
    CHECK(hits[r].t == Approx(expect).epsilon(1e-4));
    const double t = hits[r].t, x = p.x[r] * t, y = p.y[r] * t, zz = p.z[r] * t;
    CHECK(zz == Approx(-1.73).margin(1e-4));
    CHECK(std::atan2(zz, std::hypot(x, y)) == Approx(el).margin(1e-5));
    CHECK(hits[r].cos_incidence == Approx(std::sin(-el)).margin(1e-4));
    ++checked;
  }
  CHECK(checked > 50u * 180u);
}

TEST_CASE("simulator: returns carry the configured range noise and dropouts", "[simulator][sensor]") {
  SensorConfig cfg;
  RayHit h;
  h.t = 20.f;
  h.cos_incidence = 1.f;
  double sum = 0, sum2 = 0;
  int valid = 0;
  const int n = 200000;
  for (int r = 0; r < n; ++r) {
    const Return ret = make_return(cfg, frame_key(11, 5), static_cast<std::uint32_t>(r), h, 0.5f);
    if (!ret.valid) continue;
    ++valid;
    sum += ret.range - 20.0;
    sum2 += (ret.range - 20.0) * (ret.range - 20.0);
    CHECK(ret.intensity >= 0.f);
    CHECK(ret.intensity < 1.f);
  }
  const double mean = sum / valid, sd = std::sqrt(sum2 / valid - mean * mean);
  CHECK(std::abs(mean) < 0.001);
  CHECK(sd == Approx(cfg.range_noise_m).epsilon(0.03));
  CHECK(1.0 - static_cast<double>(valid) / n == Approx(cfg.dropout_prob).margin(0.003));
  // Same inputs, same return: nothing depends on call order.
  const Return a = make_return(cfg, frame_key(11, 5), 77, h, 0.5f), b = make_return(cfg, frame_key(11, 5), 77, h, 0.5f);
  CHECK(a.range == b.range);
  CHECK(a.intensity == b.intensity);
  // Grazing incidence drops most returns.
  h.cos_incidence = 0.02f;
  int grazing = 0;
  for (int r = 0; r < 10000; ++r) grazing += make_return(cfg, frame_key(11, 5), static_cast<std::uint32_t>(r), h, 0.5f).valid;
  CHECK(grazing < 7000);
}
