#include "segmap/sim/mesh.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>

#include "segmap/sim/random.hpp"

namespace segmap::sim {

using Eigen::Vector3d;
using Eigen::Vector3f;

std::uint32_t add_object(std::vector<ObjectInfo>& objects, std::uint16_t semantic, std::uint16_t instance,
                         float reflectivity) {
  ObjectInfo o;
  o.semantic = semantic;
  o.instance = instance;
  o.reflectivity = reflectivity;
  objects.push_back(o);
  return static_cast<std::uint32_t>(objects.size() - 1);
}

void Mesh::clear() {
  vertices.clear();
  triangles.clear();
  triangle_object.clear();
}

void Mesh::append(const Mesh& other) {
  const int base = static_cast<int>(vertices.size());
  vertices.insert(vertices.end(), other.vertices.begin(), other.vertices.end());
  for (const auto& t : other.triangles) triangles.emplace_back(t.array() + base);
  triangle_object.insert(triangle_object.end(), other.triangle_object.begin(), other.triangle_object.end());
}

void Mesh::add_triangle(const Vector3f& a, const Vector3f& b, const Vector3f& c, std::uint32_t obj,
                        std::vector<ObjectInfo>& objects) {
  const int i = static_cast<int>(vertices.size());
  vertices.push_back(a);
  vertices.push_back(b);
  vertices.push_back(c);
  triangles.emplace_back(i, i + 1, i + 2);
  triangle_object.push_back(obj);
  auto& bb = objects[obj].bounds;
  bb.extend(a);
  bb.extend(b);
  bb.extend(c);
}

void Mesh::add_quad(const Vector3f& a, const Vector3f& b, const Vector3f& c, const Vector3f& d,
                    std::uint32_t obj, std::vector<ObjectInfo>& objects) {
  // Shared vertices inside the quad, so a ray cannot slip through its diagonal.
  const int i = static_cast<int>(vertices.size());
  vertices.push_back(a);
  vertices.push_back(b);
  vertices.push_back(c);
  vertices.push_back(d);
  triangles.emplace_back(i, i + 1, i + 2);
  triangles.emplace_back(i, i + 2, i + 3);
  triangle_object.push_back(obj);
  triangle_object.push_back(obj);
  auto& bb = objects[obj].bounds;
  for (const auto* p : {&a, &b, &c, &d}) bb.extend(*p);
}

namespace {

// The 8 corners of a box-like solid, bottom 0-3 then top 4-7 (counter-clockwise), as 6 quads.
void add_hexahedron(Mesh& m, const Vector3f (&c)[8], std::uint32_t obj, std::vector<ObjectInfo>& objects) {
  m.add_quad(c[0], c[1], c[2], c[3], obj, objects);
  m.add_quad(c[4], c[5], c[6], c[7], obj, objects);
  for (int k = 0; k < 4; ++k) {
    const int n = (k + 1) % 4;
    m.add_quad(c[k], c[n], c[4 + n], c[4 + k], obj, objects);
  }
}

Vector3f tf(const Eigen::Isometry3d& T, double x, double y, double z) {
  return (T * Vector3d(x, y, z)).cast<float>();
}

}  // namespace

void Mesh::add_box(const Eigen::Isometry3d& T, const Vector3d& h, std::uint32_t obj,
                   std::vector<ObjectInfo>& objects) {
  const Vector3f c[8] = {tf(T, -h.x(), -h.y(), -h.z()), tf(T, h.x(), -h.y(), -h.z()), tf(T, h.x(), h.y(), -h.z()),
                         tf(T, -h.x(), h.y(), -h.z()),  tf(T, -h.x(), -h.y(), h.z()), tf(T, h.x(), -h.y(), h.z()),
                         tf(T, h.x(), h.y(), h.z()),    tf(T, -h.x(), h.y(), h.z())};
  add_hexahedron(*this, c, obj, objects);
}

void Mesh::add_frustum(const Eigen::Isometry3d& T, const Eigen::Vector2d& b, const Eigen::Vector2d& t,
                       double height, double sx, std::uint32_t obj, std::vector<ObjectInfo>& objects) {
  const Vector3f c[8] = {tf(T, -b.x(), -b.y(), 0),           tf(T, b.x(), -b.y(), 0),
                         tf(T, b.x(), b.y(), 0),             tf(T, -b.x(), b.y(), 0),
                         tf(T, sx - t.x(), -t.y(), height),  tf(T, sx + t.x(), -t.y(), height),
                         tf(T, sx + t.x(), t.y(), height),   tf(T, sx - t.x(), t.y(), height)};
  add_hexahedron(*this, c, obj, objects);
}

void Mesh::add_prism(const Eigen::Isometry3d& T, double r, double height, int sides, std::uint32_t obj,
                     std::vector<ObjectInfo>& objects) {
  const Vector3f bottom = tf(T, 0, 0, 0), top = tf(T, 0, 0, height);
  for (int k = 0; k < sides; ++k) {
    const double a0 = 2 * M_PI * k / sides, a1 = 2 * M_PI * (k + 1) / sides;
    const Vector3f p0 = tf(T, r * std::cos(a0), r * std::sin(a0), 0), p1 = tf(T, r * std::cos(a1), r * std::sin(a1), 0);
    const Vector3f q0 = tf(T, r * std::cos(a0), r * std::sin(a0), height),
                   q1 = tf(T, r * std::cos(a1), r * std::sin(a1), height);
    add_quad(p0, p1, q1, q0, obj, objects);
    add_triangle(top, q0, q1, obj, objects);
    add_triangle(bottom, p1, p0, obj, objects);
  }
}

void Mesh::add_wheel(const Eigen::Isometry3d& T, double r, double w, int sides, std::uint32_t obj,
                     std::vector<ObjectInfo>& objects) {
  Eigen::Isometry3d R = T;
  R.rotate(Eigen::AngleAxisd(-M_PI / 2, Vector3d::UnitX()));  // prism axis z -> y
  R.translate(Vector3d(0, 0, -w / 2));
  add_prism(R, r, w, sides, obj, objects);
}

void Mesh::add_blob(const Vector3d& centre, const Vector3d& radii, double roughness, int levels, Rng& rng,
                    std::uint32_t obj, std::vector<ObjectInfo>& objects) {
  // Icosahedron, subdivided; midpoints shared through a map so the blob stays closed.
  const double p = (1 + std::sqrt(5.0)) / 2;
  std::vector<Vector3d> v = {{-1, p, 0}, {1, p, 0}, {-1, -p, 0}, {1, -p, 0}, {0, -1, p}, {0, 1, p},
                             {0, -1, -p}, {0, 1, -p}, {p, 0, -1}, {p, 0, 1}, {-p, 0, -1}, {-p, 0, 1}};
  for (auto& x : v) x.normalize();
  std::vector<Eigen::Vector3i> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                    {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                    {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                    {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      return mid[key] = static_cast<int>(v.size() - 1);
    };
    std::vector<Eigen::Vector3i> g;
    for (const auto& t : f) {
      const int a = midpoint(t[0], t[1]), b = midpoint(t[1], t[2]), c = midpoint(t[2], t[0]);
      g.push_back({t[0], a, c});
      g.push_back({t[1], b, a});
      g.push_back({t[2], c, b});
      g.push_back({a, b, c});
    }
    f.swap(g);
  }
  std::vector<Vector3f> w(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) {
    const double s = 1.0 + roughness * rng.uniform(-1.0, 1.0);
    w[i] = (centre + s * v[i].cwiseProduct(radii)).cast<float>();
  }
  for (const auto& t : f) add_triangle(w[t[0]], w[t[1]], w[t[2]], obj, objects);
}

void Mesh::add_draped_rect(double x0, double x1, double y0, double y1, double offset, double step, bool skirt,
                           HeightFn h, const void* ctx, std::uint32_t obj, std::vector<ObjectInfo>& objects) {
  const int nx = std::max(1, static_cast<int>(std::ceil((x1 - x0) / step)));
  const int ny = std::max(1, static_cast<int>(std::ceil((y1 - y0) / step)));
  auto P = [&](int i, int j, double off) {
    const double x = x0 + (x1 - x0) * i / nx, y = y0 + (y1 - y0) * j / ny;
    return Vector3f(static_cast<float>(x), static_cast<float>(y), static_cast<float>(h(ctx, x, y) + off));
  };
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j)
      add_quad(P(i, j, offset), P(i + 1, j, offset), P(i + 1, j + 1, offset), P(i, j + 1, offset), obj, objects);
  if (!skirt) return;
  const double low = -0.05;
  for (int i = 0; i < nx; ++i) {
    add_quad(P(i, 0, low), P(i + 1, 0, low), P(i + 1, 0, offset), P(i, 0, offset), obj, objects);
    add_quad(P(i, ny, low), P(i + 1, ny, low), P(i + 1, ny, offset), P(i, ny, offset), obj, objects);
  }
  for (int j = 0; j < ny; ++j) {
    add_quad(P(0, j, low), P(0, j + 1, low), P(0, j + 1, offset), P(0, j, offset), obj, objects);
    add_quad(P(nx, j, low), P(nx, j + 1, low), P(nx, j + 1, offset), P(nx, j, offset), obj, objects);
  }
}

}  // namespace segmap::sim
