#pragma once
// Eigenvalue-based shape features of a segment (Weinmann et al. 2014), the paper's
// handcrafted baseline descriptor.
//
// From the covariance of the points, eigenvalues l1 >= l2 >= l3 >= 0 (descending) are
// normalised to e_i = l_i / (l1 + l2 + l3). Then
//   linearity    (e1 - e2) / e1        planarity        (e2 - e3) / e1
//   scattering   e3 / e1               omnivariance     (e1 e2 e3)^(1/3)
//   anisotropy   (e1 - e3) / e1        eigenentropy     -sum_i e_i ln(e_i)   (0 ln 0 = 0)
//   change of curvature  e3 / (e1 + e2 + e3) = e3
// and optionally the vertical extent max z - min z [m] as an eighth value.

#include <array>
#include <vector>

#include <Eigen/Core>

namespace segmap::description {

struct EigenvalueFeatures {
  double linearity = 0, planarity = 0, scattering = 0, omnivariance = 0, anisotropy = 0, eigenentropy = 0,
         change_of_curvature = 0;
  double vertical_extent = 0;
  /// Normalised eigenvalues, descending.
  Eigen::Vector3d normalized_eigenvalues = Eigen::Vector3d::Zero();
};

struct EigenvalueFeatureConfig {
  bool vertical_extent = false;

  template <class V>
  void visit(V& v) {
    v.field("vertical_extent", vertical_extent, "Append the vertical extent (max z - min z) as an 8th value.");
  }
};

/// Features of a point set. Throws InputError for fewer than 3 points. A set with no
/// spread at all (every point equal) gives all zeros.
EigenvalueFeatures eigenvalue_features(const std::vector<Eigen::Vector3f>& points);

/// The features as a descriptor vector: 7 values in the order above, plus the vertical
/// extent when configured.
std::vector<float> eigenvalue_descriptor(const std::vector<Eigen::Vector3f>& points,
                                         const EigenvalueFeatureConfig& config = {});

}  // namespace segmap::description
