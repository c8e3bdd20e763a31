#pragma once
// Quality of a decoder reconstruction (paper Section 5.4): the fraction of points that
// have a counterpart within `radius` (one voxel) in the other cloud, averaged over both
// directions. 1 for a cloud against itself; it falls as the clouds move apart.

#include <vector>

#include <Eigen/Core>

namespace segmap::evaluation {

/// Fraction of `a`'s points with a point of `b` within `radius` (0 when `a` is empty).
double fraction_with_counterpart(const std::vector<Eigen::Vector3f>& a, const std::vector<Eigen::Vector3f>& b,
                                 double radius);
/// The mean of both directions.
double reconstruction_ratio(const std::vector<Eigen::Vector3f>& original,
                            const std::vector<Eigen::Vector3f>& reconstruction, double radius);

}  // namespace segmap::evaluation
