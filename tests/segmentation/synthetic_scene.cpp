#include "synthetic_scene.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

namespace segmap::test {

double Scene::ground_z(double x, double y) const {
  const double k = 2 * M_PI / bump_wavelength;
  return slope_x * x + slope_y * y + bump_amplitude * std::sin(k * x) * std::cos(0.7 * k * y);
}

Pose sensor_pose(const Scene& scene, double x, double y, double yaw, const LidarModel& lidar) {
  Pose T = Pose::Identity();
  T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(x, y, scene.ground_z(x, y) + lidar.sensor_height);
  return T;
}

namespace {

// Distance along the unit ray to the box, or +inf.
double hit_box(const Box& b, const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
  double t0 = 0, t1 = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-12) {
      if (o[a] < b.lo[a] || o[a] > b.hi[a]) return std::numeric_limits<double>::infinity();
      continue;
    }
    double ta = (b.lo[a] - o[a]) / d[a], tb = (b.hi[a] - o[a]) / d[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return std::numeric_limits<double>::infinity();
  }
  return t0 > 0 ? t0 : std::numeric_limits<double>::infinity();
}

double hit_ground(const Scene& s, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double tmax) {
  auto f = [&](double t) {
    const Eigen::Vector3d p = o + t * d;
    return p.z() - s.ground_z(p.x(), p.y());
  };
  double prev = 0, fp = f(0);
  for (double t = 0.5; t <= tmax; t += 0.5) {
    const double ft = f(t);
    if (ft < 0 && fp >= 0) {
      double a = prev, b = t;
      for (int i = 0; i < 30; ++i) {
        const double m = 0.5 * (a + b);
        (f(m) >= 0 ? a : b) = m;
      }
      return 0.5 * (a + b);
    }
    prev = t;
    fp = ft;
  }
  return std::numeric_limits<double>::infinity();
}

}  // namespace

SimScan simulate(const Scene& scene, const Pose& T, const LidarModel& lidar) {
  SimScan out;
  const Eigen::Vector3d o = T.translation();
  const Eigen::Matrix3d Rinv = T.linear().transpose();
  // Only boxes that can be reached.
  std::vector<const Box*> near;
  for (const Box& b : scene.boxes) {
    const Eigen::Vector3d c = 0.5 * (b.lo + b.hi);
    if ((c - o).head<2>().norm() < lidar.max_range + (b.hi - b.lo).norm()) near.push_back(&b);
  }
  for (int i = 0; i < lidar.beams; ++i) {
    const double el = (lidar.min_elevation_deg +
                       (lidar.max_elevation_deg - lidar.min_elevation_deg) * i / std::max(1, lidar.beams - 1)) *
                      M_PI / 180.0;
    for (int j = 0; j < lidar.azimuths; ++j) {
      const double az = 2 * M_PI * j / lidar.azimuths;
      const Eigen::Vector3d ds(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
      const Eigen::Vector3d d = T.linear() * ds;
      double best = lidar.max_range;
      const Box* hit = nullptr;
      for (const Box* b : near) {
        const double t = hit_box(*b, o, d);
        if (t < best) {
          best = t;
          hit = b;
        }
      }
      bool ground = false;
      if (d.z() < 0) {
        const double tg = hit_ground(scene, o, d, best);
        if (tg < best) {
          best = tg;
          ground = true;
          hit = nullptr;
        }
      }
      if (!hit && !ground) continue;
      const Eigen::Vector3d ps = Rinv * (o + best * d - o);
      out.points.push_back({static_cast<float>(ps.x()), static_cast<float>(ps.y()), static_cast<float>(ps.z()), 0.f});
      out.labels.push_back(ground ? PointLabel{40, 0} : PointLabel{hit->semantic, hit->instance});
    }
  }
  return out;
}

Scene road_scene(double length, unsigned seed, double slope_x, double bump) {
  Scene s;
  s.slope_x = slope_x;
  s.bump_amplitude = bump;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::uint16_t instance = 1;
  for (double x = -40; x < length + 40; x += 7.0 + 6.0 * u(rng)) {
    for (int side = -1; side <= 1; side += 2) {
      const double r = u(rng);
      Box b;
      if (r < 0.5) {  // a parked car
        const double cx = x, cy = side * (4.0 + u(rng));
        b.lo = {cx - 2.0, cy - 0.9, 0};
        b.hi = {cx + 2.0, cy + 0.9, 1.5};
        b.semantic = 10;
      } else if (r < 0.8) {  // a piece of wall
        const double cx = x, cy = side * (10.0 + 3.0 * u(rng));
        b.lo = {cx - 3.0, cy - 0.3, 0};
        b.hi = {cx + 3.0, cy + 0.3, 2.5 + 2 * u(rng)};
        b.semantic = 50;
      } else {
        continue;
      }
      // Cars have a ground clearance (as measured from the highest ground under them);
      // walls are sunk into the uneven ground.
      double gmin = 1e9, gmax = -1e9;
      for (double fx = 0; fx <= 1.0; fx += 0.25)
        for (double fy = 0; fy <= 1.0; fy += 0.5) {
          const double g = s.ground_z(b.lo.x() + fx * (b.hi.x() - b.lo.x()), b.lo.y() + fy * (b.hi.y() - b.lo.y()));
          gmin = std::min(gmin, g);
          gmax = std::max(gmax, g);
        }
      const double base = b.semantic == 10 ? gmax + 0.25 : gmin - 0.3;
      b.lo.z() += base;
      b.hi.z() += base;
      b.instance = instance++;
      s.boxes.push_back(b);
    }
  }
  return s;
}

Scene street_scene(double length, unsigned seed) {
  Scene s = road_scene(length, seed, 0.03, 0.2);
  std::mt19937 rng(seed + 1000);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::uint16_t instance = 5000;
  auto stand = [&](Box b) {
    const double gz = s.ground_z(0.5 * (b.lo.x() + b.hi.x()), 0.5 * (b.lo.y() + b.hi.y()));
    b.lo.z() += gz - 0.3;
    b.hi.z() += gz;
    b.instance = instance++;
    s.boxes.push_back(b);
  };
  for (int side = -1; side <= 1; side += 2) {
    for (double x = -60; x < length + 60;) {  // facades 10-30 m long, gaps 2-8 m
      const double len = 10 + 20 * u(rng), depth = 15 + 4 * u(rng);
      Box b;
      b.lo = {x, side > 0 ? depth : -depth - 8, 0};
      b.hi = {x + len, side > 0 ? depth + 8 : -depth, 8 + 10 * u(rng)};
      b.semantic = 50;
      stand(b);
      x += len + 2 + 6 * u(rng);
    }
    for (double x = -50; x < length + 50; x += 6 + 10 * u(rng)) {  // poles and bushes on the sidewalk
      Box b;
      const double y = side * (8 + 4 * u(rng));
      if (u(rng) < 0.5) {
        b.lo = {x - 0.1, y - 0.1, 0};
        b.hi = {x + 0.1, y + 0.1, 4 + 3 * u(rng)};
        b.semantic = 80;
      } else {
        const double r = 0.5 + u(rng);
        b.lo = {x - r, y - r, 0};
        b.hi = {x + r, y + r, 0.5 + 1.5 * u(rng)};
        b.semantic = 70;
      }
      stand(b);
    }
  }
  return s;
}

}  // namespace segmap::test
