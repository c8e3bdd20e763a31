#pragma once
// Convex polytopes as face polygons with their planes: built as the convex hull of a
// point set (qhull), clipped exactly by half-spaces, and measured (volume). The exact
// intersection of two hulls is one hull clipped by every face plane of the other.

#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace segmap::tools {

struct ConvexPolytope {
  struct Face {
    std::vector<Eigen::Vector3d> vertices;  ///< a planar convex polygon, in cycle order
    Eigen::Vector3d normal;                 ///< outward unit normal
    double offset = 0.0;                    ///< inside: normal . x + offset <= 0
  };
  std::vector<Face> faces;

  bool empty() const { return faces.empty(); }
  double volume() const;
  /// Whether x lies inside every face plane (with tolerance `eps`).
  bool contains(const Eigen::Vector3d& x, double eps = 1e-9) const;
  /// The part of this polytope on the inside of the plane normal . x + offset <= 0.
  ConvexPolytope clipped(const Eigen::Vector3d& normal, double offset) const;
  /// This ∩ other, exactly (up to floating point).
  ConvexPolytope intersection(const ConvexPolytope& other) const;
};

/// Convex hull of the points. Flat, collinear or too few points give an empty polytope
/// (volume 0) instead of an error: such segments simply have no volume to overlap.
ConvexPolytope convex_hull(const std::vector<Eigen::Vector3d>& points);

/// Jaccard index of two convex polytopes: V(A ∩ B) / V(A ∪ B); 0 when either is empty.
double jaccard_index(const ConvexPolytope& a, const ConvexPolytope& b);

}  // namespace segmap::tools
