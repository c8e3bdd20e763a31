#include <cmath>

#include "segmap/sim/world.hpp"

namespace segmap::sim {

double Terrain::height(double x, double y) const {
  if (amplitude == 0) return 0;
  const double k = 2 * M_PI / wavelength;
  return amplitude * (0.6 * std::sin(k * x + phase[0]) * std::cos(k * 0.77 * y + phase[1]) +
                      0.4 * std::sin(k * 1.43 * (0.8 * x + 0.6 * y) + phase[2]) + 0.15 * std::cos(k * 2.1 * y + phase[3]));
}

Eigen::Vector2d Terrain::gradient(double x, double y) const {
  const double e = 0.25;
  return {(height(x + e, y) - height(x - e, y)) / (2 * e), (height(x, y + e) - height(x, y - e)) / (2 * e)};
}

Eigen::Isometry3d ground_pose(const Terrain& terrain, const Eigen::Vector2d& xy, double heading) {
  const Eigen::Vector2d g = terrain.gradient(xy.x(), xy.y());
  const Eigen::Vector3d up = Eigen::Vector3d(-g.x(), -g.y(), 1.0).normalized();
  const Eigen::Vector3d fwd0(std::cos(heading), std::sin(heading), 0);
  const Eigen::Vector3d fwd = (fwd0 - fwd0.dot(up) * up).normalized();
  Eigen::Matrix3d R;
  R.col(0) = fwd;
  R.col(1) = up.cross(fwd);
  R.col(2) = up;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = Eigen::Vector3d(xy.x(), xy.y(), terrain.height(xy.x(), xy.y()));
  return T;
}

}  // namespace segmap::sim
