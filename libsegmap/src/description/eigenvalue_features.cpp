#include "segmap/description/eigenvalue_features.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <string>

#include <Eigen/Eigenvalues>

#include "segmap/common/error.hpp"

namespace segmap::description {

EigenvalueFeatures eigenvalue_features(const std::vector<Eigen::Vector3f>& points) {
  if (points.size() < 3)
    throw InputError("eigenvalue features need at least 3 points, got " + std::to_string(points.size()));
  // Two passes in double around the mean: world coordinates are large, segments small.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  double zmin = points[0].z(), zmax = points[0].z();
  for (const auto& p : points) {
    mean += p.cast<double>();
    zmin = std::min(zmin, static_cast<double>(p.z()));
    zmax = std::max(zmax, static_cast<double>(p.z()));
  }
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : points) {
    const Eigen::Vector3d d = p.cast<double>() - mean;
    cov += d * d.transpose();
  }
  cov /= static_cast<double>(points.size());

  EigenvalueFeatures f;
  f.vertical_extent = zmax - zmin;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov, Eigen::EigenvaluesOnly);
  // Eigen returns them ascending; the features are defined on descending order.
  Eigen::Vector3d l = es.eigenvalues().cwiseMax(0.0);
  std::sort(l.data(), l.data() + 3, std::greater<double>());
  const double sum = l.sum();
  if (!(sum > 0)) return f;
  const Eigen::Vector3d e = l / sum;
  f.normalized_eigenvalues = e;
  f.linearity = (e(0) - e(1)) / e(0);
  f.planarity = (e(1) - e(2)) / e(0);
  f.scattering = e(2) / e(0);
  f.omnivariance = std::cbrt(e(0) * e(1) * e(2));
  f.anisotropy = (e(0) - e(2)) / e(0);
  double h = 0;
  for (int i = 0; i < 3; ++i)
    if (e(i) > 0) h -= e(i) * std::log(e(i));
  f.eigenentropy = h;
  f.change_of_curvature = e(2) / (e(0) + e(1) + e(2));
  return f;
}

std::vector<float> eigenvalue_descriptor(const std::vector<Eigen::Vector3f>& points,
                                         const EigenvalueFeatureConfig& config) {
  const EigenvalueFeatures f = eigenvalue_features(points);
  std::vector<float> d{static_cast<float>(f.linearity),    static_cast<float>(f.planarity),
                       static_cast<float>(f.scattering),   static_cast<float>(f.omnivariance),
                       static_cast<float>(f.anisotropy),   static_cast<float>(f.eigenentropy),
                       static_cast<float>(f.change_of_curvature)};
  if (config.vertical_extent) d.push_back(static_cast<float>(f.vertical_extent));
  return d;
}

}  // namespace segmap::description
