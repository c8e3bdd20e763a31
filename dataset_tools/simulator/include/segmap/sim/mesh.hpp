#pragma once
// Triangle soup with one object per triangle, and the primitives the town is built from.

#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace segmap::sim {

class Rng;

/// A labelled thing in the world: a building, a car, a tree trunk, the road...
struct ObjectInfo {
  std::uint16_t semantic = 0;
  /// 0 for ground ("stuff"); unique otherwise.
  std::uint16_t instance = 0;
  /// Diffuse reflectivity in [0, 1] (drives intensity and dropouts).
  float reflectivity = 0.3f;
  /// Probability that a ray crossing one of its surfaces goes on through it (foliage, chain-link
  /// fences); 0 for solid things. Decided per ray and crossing, deterministically.
  float transmission = 0.f;
  /// World-frame bounding box, grown as triangles are added.
  Eigen::AlignedBox3f bounds;
};

/// Height of the ground at (x, y).
using HeightFn = double (*)(const void* ctx, double x, double y);

class Mesh {
 public:
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3i> triangles;
  /// Index into the object table, one per triangle.
  std::vector<std::uint32_t> triangle_object;

  std::size_t num_triangles() const { return triangles.size(); }
  void clear();
  void append(const Mesh& other);

  /// Adds a triangle of object `obj`, growing `objects[obj].bounds`.
  void add_triangle(const Eigen::Vector3f& a, const Eigen::Vector3f& b, const Eigen::Vector3f& c,
                    std::uint32_t obj, std::vector<ObjectInfo>& objects);
  void add_quad(const Eigen::Vector3f& a, const Eigen::Vector3f& b, const Eigen::Vector3f& c,
                const Eigen::Vector3f& d, std::uint32_t obj, std::vector<ObjectInfo>& objects);

  /// Box of half sizes `half` centred at the origin of `T`.
  void add_box(const Eigen::Isometry3d& T, const Eigen::Vector3d& half, std::uint32_t obj,
               std::vector<ObjectInfo>& objects);
  /// Box from z = 0 to `height` in `T`, bottom half sizes `bottom`, top half sizes `top`, top
  /// shifted by `top_shift_x` along x (car cabins, sloped van fronts).
  void add_frustum(const Eigen::Isometry3d& T, const Eigen::Vector2d& bottom, const Eigen::Vector2d& top,
                   double height, double top_shift_x, std::uint32_t obj, std::vector<ObjectInfo>& objects);
  /// Vertical prism (cylinder with `sides` faces) from z = 0 to `height` in `T`.
  void add_prism(const Eigen::Isometry3d& T, double radius, double height, int sides, std::uint32_t obj,
                 std::vector<ObjectInfo>& objects);
  /// Horizontal wheel-like prism along y of `T`.
  void add_wheel(const Eigen::Isometry3d& T, double radius, double width, int sides, std::uint32_t obj,
                 std::vector<ObjectInfo>& objects);
  /// Irregular closed blob (canopy, bush): an icosphere with radii `radii`, each vertex pushed
  /// radially by up to `roughness` (fraction), subdivided `levels` times.
  void add_blob(const Eigen::Vector3d& centre, const Eigen::Vector3d& radii, double roughness, int levels,
                Rng& rng, std::uint32_t obj, std::vector<ObjectInfo>& objects);
  /// Surface following the terrain over [x0,x1] x [y0,y1] at height h(x,y) + offset, cells at most
  /// `step` wide; with `skirt` also vertical sides down to h(x,y) - 0.05 (curbs).
  void add_draped_rect(double x0, double x1, double y0, double y1, double offset, double step, bool skirt,
                       HeightFn h, const void* ctx, std::uint32_t obj, std::vector<ObjectInfo>& objects);
};

/// Adds an object to the table, returns its index.
std::uint32_t add_object(std::vector<ObjectInfo>& objects, std::uint16_t semantic, std::uint16_t instance,
                         float reflectivity);

}  // namespace segmap::sim
