#include "analytic_world.hpp"

#include <cmath>
#include <functional>
#include <random>

#include "segmap/common/pose_math.hpp"

namespace segmap::test {

std::optional<double> AnalyticWorld::cast(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double max_range) const {
  double best = max_range;
  bool hit = false;
  if (ground && d.z() < -1e-12) {
    const double t = -o.z() / d.z();
    if (t > 0 && t < best) best = t, hit = true;
  }
  for (const Box& b : boxes) {
    double t0 = 0, t1 = best;
    bool miss = false;
    for (int k = 0; k < 3 && !miss; ++k) {
      if (std::abs(d[k]) < 1e-12) {
        if (o[k] < b.lo[k] || o[k] > b.hi[k]) miss = true;
        continue;
      }
      double a = (b.lo[k] - o[k]) / d[k], c = (b.hi[k] - o[k]) / d[k];
      if (a > c) std::swap(a, c);
      t0 = std::max(t0, a);
      t1 = std::min(t1, c);
      if (t0 > t1) miss = true;
    }
    if (!miss && t0 > 1e-9 && t0 < best) best = t0, hit = true;
  }
  if (!hit) return std::nullopt;
  return best;
}

AnalyticWorld AnalyticWorld::street(double length, unsigned seed) {
  AnalyticWorld w;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int side = -1; side <= 1; side += 2) {
    for (double x = -50; x < length + 50;) {  // buildings, their facades broken by pilasters and bays
      const double len = 6 + 14 * u(rng), gap = u(rng) < 0.5 ? 2 + 6 * u(rng) : 0.3;
      const double front = 8 + 3 * u(rng), depth = 6 + 10 * u(rng), h = 5 + 15 * u(rng);
      const double y0 = side > 0 ? front : -front - depth, y1 = side > 0 ? front + depth : -front;
      w.boxes.push_back({{x, y0, 0}, {x + len, y1, h}});
      for (double px = x + 0.5 + 2 * u(rng); px < x + len - 1; px += 1.5 + 3 * u(rng)) {
        const double d = 0.2 + 0.6 * u(rng), wd = 0.3 + 1.2 * u(rng);
        const double yf = side > 0 ? front : -front;
        w.boxes.push_back({{px, side > 0 ? yf - d : yf, 0}, {px + wd, side > 0 ? yf : yf + d, h * (0.3 + 0.7 * u(rng))}});
      }
      x += len + gap;
    }
    for (double x = -45; x < length + 45; x += 3 + 6 * u(rng)) {  // poles, trees and parked cars
      const double y = side * (5.8 + 1.2 * u(rng)), r = u(rng);
      if (r < 0.4) {
        w.boxes.push_back({{x, y - 0.12, 0}, {x + 0.25, y + 0.12, 3 + 5 * u(rng)}});
      } else if (r < 0.6) {
        w.boxes.push_back({{x, y - 0.2, 0}, {x + 0.4, y + 0.2, 2.5}});
        w.boxes.push_back({{x - 1.2, y - 1.5, 2.5}, {x + 1.6, y + 1.5, 5 + 2 * u(rng)}});
      } else {
        w.boxes.push_back({{x, y - 0.9, 0}, {x + 4.2, y + 0.9, 1.5}});
      }
    }
  }
  return w;
}

AnalyticWorld AnalyticWorld::corridor() {
  AnalyticWorld w;
  w.boxes.push_back({{-1e5, 6, 0}, {1e5, 9, 12}});
  w.boxes.push_back({{-1e5, -9, 0}, {1e5, -6, 12}});
  return w;
}

Revolution spin(const AnalyticWorld& world, const Pose& T, const std::optional<Pose>& motion, int beams, int azimuths,
                double max_range, double noise_m) {
  Revolution r;
  std::mt19937 rng(static_cast<unsigned>(std::hash<double>()(T.translation().x() * 1000 + T.translation().y())));
  std::normal_distribution<double> normal(0.0, 1.0);
  const Eigen::Matrix<double, 6, 1> xi = motion ? se3_log(*motion) : Eigen::Matrix<double, 6, 1>::Zero();
  for (int a = 0; a < azimuths; ++a) {
    // Clockwise from behind: tau = 0.5 (1 - atan2(y, x) / pi), so the azimuth is pi (1 - 2 tau).
    const double tau = (a + 0.5) / azimuths;
    const double az = M_PI * (1.0 - 2.0 * tau);
    const Pose Ts = T * se3_exp((tau - 0.5) * xi);
    for (int b = 0; b < beams; ++b) {
      const double el = (2.0 - 26.0 * b / (beams - 1)) * M_PI / 180.0;
      const Eigen::Vector3d d_s(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
      const Eigen::Vector3d d_w = Ts.linear() * d_s;
      const auto t = world.cast(Ts.translation(), d_w, max_range);
      if (!t) continue;
      // Range noise (a real sensor's, 2 cm like the simulator's), seeded by the ray and the pose.
      const double range = *t + noise_m * normal(rng);
      const Eigen::Vector3d p = d_s * range;
      r.points.push_back({static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()), 0.5f});
      r.times.push_back(static_cast<float>(tau));
      r.world.push_back(Ts.translation() + d_w * range);
    }
  }
  return r;
}

}  // namespace segmap::test
