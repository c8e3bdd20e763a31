#include "segmap/sim/odometry.hpp"

#include <cmath>
#include <vector>

#include "segmap/sim/random.hpp"

namespace segmap::sim {

namespace {

// Variance of the mean of an Ornstein-Uhlenbeck process over a window of length L,
// relative to its stationary variance, for correlation length l.
double window_factor(double L, double l) {
  const double x = L / l;
  return x < 1e-6 ? 1.0 : 2.0 * (x - 1.0 + std::exp(-x)) / (x * x);
}

struct Ou {
  double value = 0, sigma = 0;
  void step(double d, double l, Rng& rng) {
    const double rho = std::exp(-d / l);
    value = rho * value + sigma * std::sqrt(1.0 - rho * rho) * rng.normal();
  }
};

}  // namespace

PoseList drift_odometry(const PoseList& truth, const OdometryConfig& cfg, std::uint64_t seed) {
  PoseList odo;
  if (truth.empty()) return odo;
  odo.reserve(truth.size());
  odo.push_back(truth.front());
  Rng rng(hash_of(seed, 0x0d0));
  const double L = cfg.segment_m, l = cfg.correlation_m;
  const double f = std::sqrt(window_factor(L, l));
  // Heading bias b [rad/m]: over a segment the heading error is b L, the lateral error b L^2 / 2.
  // The rest of the translation budget goes to the scale error s.
  const double sb = cfg.rotation_deg_per_m * M_PI / 180.0 / f;
  const double t = cfg.translation_pct / 100.0, lateral = sb * f * L / 2;
  const double ss = std::sqrt(std::max(0.0, t * t - lateral * lateral)) / f;
  Ou scale{0, ss}, yaw{0, sb}, pitch{0, 0.1 * sb}, roll{0, 0.1 * sb};
  for (Ou* p : {&scale, &yaw, &pitch, &roll}) p->value = p->sigma * rng.normal();
  for (std::size_t k = 1; k < truth.size(); ++k) {
    const Pose rel = truth[k - 1].inverse() * truth[k];
    const double d = rel.translation().norm();
    if (d > 0) {
      for (Ou* p : {&scale, &yaw, &pitch, &roll}) p->step(d, l, rng);
    }
    Pose noisy = rel;
    noisy.translation() *= 1.0 + scale.value;
    noisy.linear() = rel.linear() * (Eigen::AngleAxisd(yaw.value * d, Eigen::Vector3d::UnitZ()) *
                                     Eigen::AngleAxisd(pitch.value * d, Eigen::Vector3d::UnitY()) *
                                     Eigen::AngleAxisd(roll.value * d, Eigen::Vector3d::UnitX()))
                                        .toRotationMatrix();
    Pose next = odo.back() * noisy;
    // Keep the rotation orthonormal over long drives.
    next.linear() = Eigen::Quaterniond(next.linear()).normalized().toRotationMatrix();
    odo.push_back(next);
  }
  return odo;
}

DriftStats relative_drift(const PoseList& truth, const PoseList& est, double segment_m, std::size_t stride) {
  DriftStats s;
  const std::size_t n = std::min(truth.size(), est.size());
  std::vector<double> dist(n, 0.0);
  for (std::size_t k = 1; k < n; ++k) dist[k] = dist[k - 1] + (truth[k].translation() - truth[k - 1].translation()).norm();
  double st = 0, sr = 0;
  std::size_t j = 0;
  for (std::size_t i = 0; i < n; i += std::max<std::size_t>(1, stride)) {
    if (j < i) j = i;
    while (j < n && dist[j] - dist[i] < segment_m) ++j;
    if (j >= n) break;
    const double len = dist[j] - dist[i];
    const Pose gt = truth[i].inverse() * truth[j];
    const Pose es = est[i].inverse() * est[j];
    const Pose e = gt.inverse() * es;
    const double te = e.translation().norm() / len;
    const double re = Eigen::AngleAxisd(e.linear()).angle() * 180.0 / M_PI / len;
    st += te * te;
    sr += re * re;
    ++s.segments;
  }
  if (s.segments) {
    s.translation_pct = 100.0 * std::sqrt(st / static_cast<double>(s.segments));
    s.rotation_deg_per_m = std::sqrt(sr / static_cast<double>(s.segments));
  }
  return s;
}

}  // namespace segmap::sim
