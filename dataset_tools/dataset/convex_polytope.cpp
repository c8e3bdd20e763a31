#include "convex_polytope.hpp"

#include <algorithm>
#include <cmath>

#include <libqhullcpp/Qhull.h>
#include <libqhullcpp/QhullError.h>
#include <libqhullcpp/QhullFacet.h>
#include <libqhullcpp/QhullFacetList.h>
#include <libqhullcpp/QhullVertex.h>
#include <libqhullcpp/QhullVertexSet.h>

namespace segmap::tools {

namespace {

double polygon_area(const std::vector<Eigen::Vector3d>& v) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (std::size_t i = 1; i + 1 < v.size(); ++i) sum += (v[i] - v[0]).cross(v[i + 1] - v[0]);
  return 0.5 * sum.norm();
}

// Orders points lying on a plane with `normal` into a convex cycle, dropping duplicates.
std::vector<Eigen::Vector3d> convex_cycle(std::vector<Eigen::Vector3d> pts, const Eigen::Vector3d& normal,
                                          double eps) {
  std::vector<Eigen::Vector3d> unique;
  for (const auto& p : pts)
    if (std::none_of(unique.begin(), unique.end(), [&](const Eigen::Vector3d& q) { return (p - q).norm() < eps; }))
      unique.push_back(p);
  if (unique.size() < 3) return {};
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : unique) c += p;
  c /= double(unique.size());
  const Eigen::Vector3d u = (std::abs(normal.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY())
                                .cross(normal)
                                .normalized();
  const Eigen::Vector3d w = normal.cross(u);
  std::sort(unique.begin(), unique.end(), [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return std::atan2((a - c).dot(w), (a - c).dot(u)) < std::atan2((b - c).dot(w), (b - c).dot(u));
  });
  return unique;
}

}  // namespace

double ConvexPolytope::volume() const {
  if (faces.empty()) return 0.0;
  // Sum of pyramids from an interior reference point (the vertex mean of a convex body).
  Eigen::Vector3d ref = Eigen::Vector3d::Zero();
  std::size_t n = 0;
  for (const auto& f : faces)
    for (const auto& v : f.vertices) ref += v, ++n;
  ref /= double(n);
  double vol = 0.0;
  for (const auto& f : faces) vol += polygon_area(f.vertices) * std::abs(f.normal.dot(ref) + f.offset) / 3.0;
  return vol;
}

bool ConvexPolytope::contains(const Eigen::Vector3d& x, double eps) const {
  if (faces.empty()) return false;
  return std::all_of(faces.begin(), faces.end(), [&](const Face& f) { return f.normal.dot(x) + f.offset <= eps; });
}

ConvexPolytope ConvexPolytope::clipped(const Eigen::Vector3d& normal, double offset) const {
  constexpr double kEps = 1e-10;
  // Wholly inside (this includes a plane that carries one of our faces): unchanged.
  // Wholly outside, or touching in a face, edge or vertex: nothing left.
  bool any_inside = false, any_outside = false;
  for (const Face& f : faces)
    for (const auto& v : f.vertices) {
      const double d = normal.dot(v) + offset;
      any_inside |= d < -kEps;
      any_outside |= d > kEps;
    }
  if (!any_outside) return *this;
  if (!any_inside) return {};
  ConvexPolytope out;
  std::vector<Eigen::Vector3d> on_plane;  // where the cut crosses the surface: the new cap face
  for (const Face& f : faces) {
    Face g{{}, f.normal, f.offset};
    const std::size_t n = f.vertices.size();
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d& a = f.vertices[i];
      const Eigen::Vector3d& b = f.vertices[(i + 1) % n];
      const double da = normal.dot(a) + offset, db = normal.dot(b) + offset;
      if (da <= kEps) g.vertices.push_back(a);
      if (std::abs(da) <= kEps) on_plane.push_back(a);
      if ((da < -kEps && db > kEps) || (da > kEps && db < -kEps)) {
        const Eigen::Vector3d x = a + (b - a) * (da / (da - db));
        g.vertices.push_back(x);
        on_plane.push_back(x);
      }
    }
    if (g.vertices.size() >= 3 && polygon_area(g.vertices) > 1e-14) out.faces.push_back(std::move(g));
  }
  if (out.faces.empty()) return {};
  auto cap = convex_cycle(std::move(on_plane), normal, 1e-9);
  if (cap.size() >= 3 && polygon_area(cap) > 1e-14) out.faces.push_back({std::move(cap), normal, offset});
  if (out.faces.size() < 4) return {};  // less than a tetrahedron: no volume left
  return out;
}

ConvexPolytope ConvexPolytope::intersection(const ConvexPolytope& other) const {
  ConvexPolytope p = *this;
  for (const Face& f : other.faces) {
    if (p.empty()) break;
    p = p.clipped(f.normal, f.offset);
  }
  return p;
}

ConvexPolytope convex_hull(const std::vector<Eigen::Vector3d>& points) {
  if (points.size() < 4) return {};
  std::vector<double> coords;
  coords.reserve(3 * points.size());
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : points) mean += p;
  mean /= double(points.size());
  // Hull around the mean for precision; translated back below.
  for (const auto& p : points) coords.insert(coords.end(), {p.x() - mean.x(), p.y() - mean.y(), p.z() - mean.z()});
  ConvexPolytope out;
  try {
    orgQhull::Qhull qh;
    qh.setErrorStream(nullptr);
    qh.setOutputStream(nullptr);
    qh.runQhull("", 3, static_cast<int>(points.size()), coords.data(), "Qt");
    for (const orgQhull::QhullFacet& f : qh.facetList()) {
      if (!f.isGood()) continue;
      ConvexPolytope::Face face;
      const orgQhull::QhullHyperplane h = f.hyperplane();
      face.normal = Eigen::Vector3d(h.coordinates()[0], h.coordinates()[1], h.coordinates()[2]);
      const double norm = face.normal.norm();
      if (norm <= 0) continue;
      face.normal /= norm;
      face.offset = h.offset() / norm - face.normal.dot(mean);
      for (const orgQhull::QhullVertex& v : f.vertices()) {
        const double* c = v.point().coordinates();
        face.vertices.emplace_back(c[0] + mean.x(), c[1] + mean.y(), c[2] + mean.z());
      }
      out.faces.push_back(std::move(face));
    }
  } catch (const orgQhull::QhullError&) {
    return {};  // flat or collinear input (qhull QH6154 and friends)
  }
  if (out.volume() <= 1e-12) return {};
  return out;
}

double jaccard_index(const ConvexPolytope& a, const ConvexPolytope& b) {
  const double va = a.volume(), vb = b.volume();
  if (va <= 0 || vb <= 0) return 0.0;
  const double vi = a.intersection(b).volume();
  const double vu = va + vb - vi;
  return vu > 0 ? std::clamp(vi / vu, 0.0, 1.0) : 0.0;
}

}  // namespace segmap::tools
