// The isosurface of a decoded occupancy grid: geometry on a known sphere, closed consistently
// oriented manifolds on noise, inside/outside against brute-force ray casting and winding
// numbers, the single-cell and empty cases, and the PLY writer.

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <unordered_map>

#include <Eigen/Geometry>
#include <catch2/catch.hpp>

#include "segmap/common/error.hpp"
#include "segmap/description/isosurface.hpp"
#include "segmap/description/preprocessing.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/io/cloud_export.hpp"
#include "test_support.hpp"

using namespace segmap;
using namespace segmap::description;

namespace {

// Every sample's position, taken from the existing inverse of the voxelization: with a
// threshold below every value, occupied_cell_centres lists all cells in buffer order.
std::vector<Eigen::Vector3f> sample_positions(const Eigen::Vector3f& scales, const PreprocessingConfig& cfg) {
  const std::vector<float> zeros(cfg.cells(), 0.f);
  auto pts = occupied_cell_centres(zeros.data(), scales, cfg, -1.f);
  REQUIRE(pts.size() == cfg.cells());
  return pts;
}

PreprocessingConfig grid(int x, int y, int z) {
  PreprocessingConfig cfg;
  cfg.grid_x = x;
  cfg.grid_y = y;
  cfg.grid_z = z;
  return cfg;
}

Eigen::Vector3d corner(const Mesh& m, std::uint32_t i) { return m.vertices[i].cast<double>(); }

// Divergence theorem: the sum of the signed volumes of the tetrahedra (origin, triangle).
// Positive for a closed mesh whose normals point outwards.
double enclosed_volume(const Mesh& m) {
  double v = 0;
  for (const auto& t : m.triangles) v += corner(m, t[0]).dot(corner(m, t[1]).cross(corner(m, t[2]))) / 6.0;
  return v;
}

double surface_area(const Mesh& m) {
  double a = 0;
  for (const auto& t : m.triangles)
    a += 0.5 * (corner(m, t[1]) - corner(m, t[0])).cross(corner(m, t[2]) - corner(m, t[0])).norm();
  return a;
}

struct Topology {
  std::size_t repeated_corners = 0;   // triangles naming a vertex twice
  std::size_t repeated_directed = 0;  // directed edges used by more than one triangle
  std::size_t unpaired = 0;           // directed edges whose reverse no triangle uses
  std::size_t unused_vertices = 0;
  std::size_t bad_links = 0;  // vertices whose surrounding triangles are not one fan
};

std::uint64_t edge_key(std::uint32_t a, std::uint32_t b) { return (std::uint64_t{a} << 32) | b; }

// A closed, consistently oriented 2-manifold: every directed edge is used once and its reverse
// once (so every undirected edge by exactly two triangles, in opposite directions), and the
// triangles around every vertex form a single cycle.
Topology topology(const Mesh& m) {
  Topology r;
  std::unordered_map<std::uint64_t, int> directed;
  // link[v]: for each triangle (v, a, b) in CCW order, a -> b.
  std::vector<std::map<std::uint32_t, std::uint32_t>> link(m.vertices.size());
  for (const auto& t : m.triangles) {
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) ++r.repeated_corners;
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = t[k], b = t[(k + 1) % 3], c = t[(k + 2) % 3];
      ++directed[edge_key(a, b)];
      link[a][b] = c;
    }
  }
  for (const auto& [key, n] : directed) {
    if (n > 1) ++r.repeated_directed;
    if (!directed.count(edge_key(static_cast<std::uint32_t>(key & 0xFFFFFFFFu), static_cast<std::uint32_t>(key >> 32))))
      ++r.unpaired;
  }
  for (const auto& l : link) {
    if (l.empty()) {
      ++r.unused_vertices;
      continue;
    }
    std::size_t steps = 0;
    std::uint32_t at = l.begin()->first;
    do {
      const auto next = l.find(at);
      if (next == l.end()) break;
      at = next->second;
      ++steps;
    } while (at != l.begin()->first && steps <= l.size());
    if (at != l.begin()->first || steps != l.size()) ++r.bad_links;
  }
  return r;
}

void check_closed_manifold(const Mesh& m) {
  const Topology t = topology(m);
  CHECK(t.repeated_corners == 0);
  CHECK(t.repeated_directed == 0);
  CHECK(t.unpaired == 0);
  CHECK(t.unused_vertices == 0);
  CHECK(t.bad_links == 0);
}

// Moller-Trumbore without culling: the ray's parameter at the triangle, or a negative value.
double ray_hit(const Eigen::Vector3d& o, const Eigen::Vector3d& dir, const Eigen::Vector3d& a,
               const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d e1 = b - a, e2 = c - a, p = dir.cross(e2);
  const double det = e1.dot(p);
  if (std::abs(det) < 1e-300) return -1;
  const Eigen::Vector3d s = o - a;
  const double u = s.dot(p) / det;
  if (u < 0 || u > 1) return -1;
  const Eigen::Vector3d q = s.cross(e1);
  const double v = dir.dot(q) / det;
  if (v < 0 || u + v > 1) return -1;
  return e2.dot(q) / det;
}

// Parity of the crossings of a ray from p in a random direction (odd = inside).
bool ray_says_inside(const Mesh& m, const Eigen::Vector3f& p, std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  const Eigen::Vector3d dir = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
  const Eigen::Vector3d o = p.cast<double>();
  int hits = 0;
  for (const auto& t : m.triangles) hits += ray_hit(o, dir, corner(m, t[0]), corner(m, t[1]), corner(m, t[2])) > 0;
  return hits % 2 == 1;
}

// Generalised winding number (sum of signed solid angles / 4 pi, Van Oosterom-Strackee):
// +1 inside a closed outward-oriented surface, 0 outside, -1 inside an inward-oriented one.
double winding_number(const Mesh& m, const Eigen::Vector3f& p) {
  const Eigen::Vector3d o = p.cast<double>();
  double sum = 0;
  for (const auto& t : m.triangles) {
    const Eigen::Vector3d a = corner(m, t[0]) - o, b = corner(m, t[1]) - o, c = corner(m, t[2]) - o;
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    sum += 2.0 * std::atan2(a.dot(b.cross(c)), la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la);
  }
  return sum / (4.0 * M_PI);
}

std::vector<float> noise(const PreprocessingConfig& cfg, std::mt19937& rng) {
  std::uniform_real_distribution<float> u(0.f, 1.f);
  std::vector<float> g(cfg.cells());
  for (auto& v : g) v = u(rng);
  return g;
}

// A level that no sample equals, so that no vertex sits on a sample and no triangle is degenerate.
void require_generic(const std::vector<float>& g, float level) {
  REQUIRE(std::none_of(g.begin(), g.end(), [&](float v) { return v == level; }));
}

template <class T>
T get(const std::string& bytes, std::size_t offset) {
  T v;
  REQUIRE(offset + sizeof(T) <= bytes.size());
  std::memcpy(&v, bytes.data() + offset, sizeof(T));
  return v;
}

std::vector<float> single_cell(const PreprocessingConfig& cfg, int x, int y, int z) {
  std::vector<float> g(cfg.cells(), 0.f);
  g[cell_index(cfg, x, y, z)] = 1.f;
  return g;
}

}  // namespace

TEST_CASE("the 0.5 level of a distance field is the sphere: vertices, volume, area, orientation",
          "[description][isosurface]") {
  const PreprocessingConfig cfg;  // 32 x 32 x 16
  const Eigen::Vector3f scales(0.1f, 0.12f, 0.15f);
  const Eigen::Vector3d centre(0.13, -0.07, 0.05);
  const double r = 0.9, width = 1.0;  // f = 0.5 + (r - |p - c|) / width, clamped to [0, 1]
  const auto pos = sample_positions(scales, cfg);
  std::vector<float> f(cfg.cells());
  for (std::size_t i = 0; i < f.size(); ++i)
    f[i] = static_cast<float>(std::clamp(0.5 + (r - (pos[i].cast<double>() - centre).norm()) / width, 0.0, 1.0));
  // Where an edge crosses the level both ends are within one edge of the sphere, so the clamp
  // does not bend the field there: along the edge, interpolating f is interpolating the distance.
  const double h = scales.cast<double>().norm();  // longest edge: the cube diagonal
  REQUIRE(0.5 * width > h);

  const Mesh m = isosurface(f.data(), scales, cfg, 0.5f);
  REQUIRE(m.triangles.size() > 1000);
  check_closed_manifold(m);

  // The distance to the centre is convex along an edge with curvature <= 1 / (r - h), so the
  // vertex (where the chord reaches r) is inside the sphere by at most h^2 / (8 (r - h)),
  // never outside (up to float rounding).
  const double sag = h * h / (8.0 * (r - h));
  double worst_in = 0, worst_out = 0;
  for (const auto& v : m.vertices) {
    const double d = (v.cast<double>() - centre).norm();
    worst_in = std::max(worst_in, r - d);
    worst_out = std::max(worst_out, d - r);
  }
  INFO("sag bound " << sag << " m, deepest vertex " << worst_in << " m, furthest out " << worst_out << " m");
  CHECK(worst_in <= sag + 1e-5);
  CHECK(worst_out <= 1e-5);

  const double volume = enclosed_volume(m), sphere_volume = 4.0 / 3.0 * M_PI * r * r * r;
  const double area = surface_area(m), sphere_area = 4.0 * M_PI * r * r;
  INFO("volume " << volume << " vs " << sphere_volume << ", area " << area << " vs " << sphere_area);
  CHECK(volume > 0);
  CHECK(std::abs(volume - sphere_volume) < 0.03 * sphere_volume);
  CHECK(std::abs(area - sphere_area) < 0.02 * sphere_area);
}

TEST_CASE("noise grids give closed, consistently oriented manifolds", "[description][isosurface]") {
  std::mt19937 rng(11);
  for (const auto& cfg : {grid(4, 4, 4), grid(8, 4, 12), PreprocessingConfig{}}) {
    for (float level : {0.25f, 0.5f, 0.8f}) {
      const auto g = noise(cfg, rng);
      require_generic(g, level);
      const Mesh m = isosurface(g.data(), Eigen::Vector3f(0.1f, 0.2f, 0.15f), cfg, level);
      INFO(cfg.grid_x << "x" << cfg.grid_y << "x" << cfg.grid_z << " level " << level << ": "
                      << m.vertices.size() << " vertices, " << m.triangles.size() << " triangles");
      REQUIRE(!m.triangles.empty());
      check_closed_manifold(m);
      CHECK(enclosed_volume(m) > 0);
    }
  }
  SECTION("binary occupancy, the decoder's target") {
    const PreprocessingConfig cfg;
    std::bernoulli_distribution occupied(0.3);
    std::vector<float> g(cfg.cells());
    for (auto& v : g) v = occupied(rng) ? 1.f : 0.f;
    const Mesh m = isosurface(g.data(), Eigen::Vector3f(0.2f, 0.1f, 0.1f), cfg);
    REQUIRE(!m.triangles.empty());
    check_closed_manifold(m);
    CHECK(enclosed_volume(m) > 0);
  }
}

TEST_CASE("ray casting and winding numbers put exactly the samples above the level inside",
          "[description][isosurface]") {
  std::mt19937 rng(23);
  const Eigen::Vector3f scales(0.1f, 0.2f, 0.15f);
  SECTION("every sample of a small grid") {
    const auto cfg = grid(8, 8, 8);
    const auto pos = sample_positions(scales, cfg);
    for (float level : {0.3f, 0.6f}) {
      const auto g = noise(cfg, rng);
      require_generic(g, level);
      const Mesh m = isosurface(g.data(), scales, cfg, level);
      std::size_t wrong_parity = 0, wrong_winding = 0;
      for (std::size_t i = 0; i < g.size(); ++i) {
        const bool inside = g[i] > level;
        wrong_parity += ray_says_inside(m, pos[i], rng) != inside;
        wrong_winding += std::abs(winding_number(m, pos[i]) - (inside ? 1.0 : 0.0)) > 1e-3;
      }
      INFO("level " << level << ", " << m.triangles.size() << " triangles");
      CHECK(wrong_parity == 0);
      CHECK(wrong_winding == 0);
    }
  }
  SECTION("random samples of a full-size grid, and points outside the grid") {
    const PreprocessingConfig cfg;
    const auto pos = sample_positions(scales, cfg);
    const auto g = noise(cfg, rng);
    require_generic(g, 0.5f);
    const Mesh m = isosurface(g.data(), scales, cfg, 0.5f);
    std::uniform_int_distribution<std::size_t> pick(0, g.size() - 1);
    std::size_t wrong = 0;
    for (int n = 0; n < 150; ++n) {
      const std::size_t i = pick(rng);
      wrong += ray_says_inside(m, pos[i], rng) != (g[i] > 0.5f);
    }
    CHECK(wrong == 0);
    // Beyond the padding nothing is inside.
    for (const Eigen::Vector3f& p : {Eigen::Vector3f(2.f, 0.f, 0.f), Eigen::Vector3f(0.f, -3.5f, 1.3f)}) {
      CHECK_FALSE(ray_says_inside(m, p, rng));
      CHECK(std::abs(winding_number(m, p)) < 1e-3);
    }
  }
}

TEST_CASE("empty grids give no mesh, one cell gives the closed 14-vertex cell around its centre",
          "[description][isosurface]") {
  const PreprocessingConfig cfg;
  const Eigen::Vector3f scales(0.1f, 0.12f, 0.15f);
  const std::vector<float> zeros(cfg.cells(), 0.f);
  const Mesh none = isosurface(zeros.data(), scales, cfg);
  CHECK(none.vertices.empty());
  CHECK(none.triangles.empty());

  std::mt19937 rng(5);
  auto low = noise(cfg, rng);
  for (auto& v : low) v *= 0.8f;
  const Mesh above_max = isosurface(low.data(), scales, cfg, 0.85f);
  CHECK(above_max.vertices.empty());
  CHECK(above_max.triangles.empty());

  // The cells at the grid's corners check the zero padding. In the triangulation a sample has 14
  // neighbours (+-d for the 7 directions d in {0,1}^3 \ 0) and lies in 24 tetrahedra, so the
  // surface around a lone sample has a vertex half-way to each neighbour and one triangle per
  // tetrahedron.
  for (const auto& c : {std::array<int, 3>{10, 20, 5}, std::array<int, 3>{0, 0, 0}, std::array<int, 3>{31, 31, 15}}) {
    const auto g = single_cell(cfg, c[0], c[1], c[2]);
    const auto centres = occupied_cell_centres(g.data(), scales, cfg);
    REQUIRE(centres.size() == 1);
    const Mesh m = isosurface(g.data(), scales, cfg);
    INFO("cell " << c[0] << " " << c[1] << " " << c[2]);
    CHECK(m.vertices.size() == 14);
    CHECK(m.triangles.size() == 24);
    check_closed_manifold(m);
    CHECK(enclosed_volume(m) > 0);
    Eigen::Vector3f mean = Eigen::Vector3f::Zero();
    for (const auto& v : m.vertices) {
      const Eigen::Vector3f off = (v - centres[0]).cwiseAbs();
      CHECK((off.array() <= scales.array() + 1e-6f).all());
      // Exactly half-way (0.5 of 0 and 1) along each axis the edge moves on.
      for (int a = 0; a < 3; ++a) CHECK((off[a] < 1e-6f || std::abs(off[a] - 0.5f * scales[a]) < 1e-6f));
      mean += v;
    }
    CHECK((mean / 14.f - centres[0]).norm() < 1e-5f);
    CHECK(winding_number(m, centres[0]) == Approx(1.0).margin(1e-6));
  }
}

TEST_CASE("append offsets the indices of the second mesh", "[description][isosurface]") {
  const PreprocessingConfig cfg;
  const Eigen::Vector3f scales(0.1f, 0.1f, 0.1f);
  const auto ga = single_cell(cfg, 3, 3, 3), gb = single_cell(cfg, 20, 7, 9);
  const Mesh a = isosurface(ga.data(), scales, cfg), b = isosurface(gb.data(), scales, cfg);
  Mesh both = a;
  append(both, b);
  REQUIRE(both.vertices.size() == a.vertices.size() + b.vertices.size());
  REQUIRE(both.triangles.size() == a.triangles.size() + b.triangles.size());
  const auto n = static_cast<std::uint32_t>(a.vertices.size());
  for (std::size_t t = 0; t < b.triangles.size(); ++t)
    for (int k = 0; k < 3; ++k) CHECK(both.triangles[a.triangles.size() + t][k] == b.triangles[t][k] + n);
  check_closed_manifold(both);
  CHECK(enclosed_volume(both) == Approx(enclosed_volume(a) + enclosed_volume(b)));
}

TEST_CASE("io::write_mesh_ply writes an isosurface as a binary PLY that reads back, failures throw and leave no file",
          "[description][isosurface]") {
  test::TempDir dir("segmap-isosurface");
  const PreprocessingConfig cfg;
  const auto g = single_cell(cfg, 4, 5, 6);
  const Mesh m = isosurface(g.data(), Eigen::Vector3f(0.1f, 0.12f, 0.15f), cfg);
  REQUIRE(m.vertices.size() == 14);
  std::vector<std::array<std::uint8_t, 3>> colours;
  for (std::size_t i = 0; i < m.vertices.size(); ++i)
    colours.push_back({static_cast<std::uint8_t>(i), static_cast<std::uint8_t>(100 + i), 7});

  const auto path = dir / "mesh.ply";
  io::write_mesh_ply(path, m.vertices, m.triangles, colours);
  const std::string bytes = io::read_file(path);
  const std::string end = "end_header\n";
  const auto header_end = bytes.find(end);
  REQUIRE(header_end != std::string::npos);
  std::istringstream header(bytes.substr(0, header_end));
  std::vector<std::string> lines;
  for (std::string l; std::getline(header, l);)
    if (l.rfind("comment", 0) != 0) lines.push_back(l);
  const std::vector<std::string> expected = {"ply",
                                             "format binary_little_endian 1.0",
                                             "element vertex 14",
                                             "property float x",
                                             "property float y",
                                             "property float z",
                                             "property uchar red",
                                             "property uchar green",
                                             "property uchar blue",
                                             "element face 24",
                                             "property list uchar uint vertex_indices"};
  CHECK(lines == expected);

  const std::size_t body = header_end + end.size();
  REQUIRE(bytes.size() == body + 14 * (3 * 4 + 3) + 24 * (1 + 3 * 4));
  for (std::size_t i : {std::size_t{0}, std::size_t{9}, std::size_t{13}}) {
    const std::size_t at = body + i * 15;
    CHECK(get<float>(bytes, at) == m.vertices[i].x());
    CHECK(get<float>(bytes, at + 4) == m.vertices[i].y());
    CHECK(get<float>(bytes, at + 8) == m.vertices[i].z());
    for (int c = 0; c < 3; ++c) CHECK(get<std::uint8_t>(bytes, at + 12 + c) == colours[i][c]);
  }
  const std::size_t faces = body + 14 * 15;
  for (std::size_t t : {std::size_t{0}, std::size_t{17}, std::size_t{23}}) {
    CHECK(get<std::uint8_t>(bytes, faces + t * 13) == 3);
    for (int k = 0; k < 3; ++k) CHECK(get<std::uint32_t>(bytes, faces + t * 13 + 1 + 4 * k) == m.triangles[t][k]);
  }

  SECTION("no colours: one grey for every vertex") {
    io::write_mesh_ply(path, m.vertices, m.triangles);
    const std::string grey = io::read_file(path);
    REQUIRE(grey.size() == bytes.size());
    const std::size_t at0 = body + 12;
    CHECK(get<std::uint8_t>(grey, at0) == get<std::uint8_t>(grey, at0 + 1));
    for (std::size_t i = 1; i < 14; ++i)
      for (int c = 0; c < 3; ++c) CHECK(get<std::uint8_t>(grey, body + i * 15 + 12 + c) == get<std::uint8_t>(grey, at0 + c));
  }
  SECTION("a folder that cannot be created throws OutputError naming it, and leaves nothing") {
    test::write_text(dir / "blocker", "x");
    const auto bad = dir / "blocker" / "sub" / "mesh.ply";
    try {
      io::write_mesh_ply(bad, m.vertices, m.triangles, colours);
      FAIL("no exception");
    } catch (const OutputError& e) {
      CHECK_THAT(e.what(), Catch::Contains((dir / "blocker").string()));
    }
    CHECK(io::read_file(dir / "blocker") == "x");
    std::size_t entries = 0;
    for (const auto& e : std::filesystem::directory_iterator(dir.path())) entries += e.path().filename() != "mesh.ply";
    CHECK(entries == 1);  // the blocker only
  }
  SECTION("a wrong number of colours throws naming the file, and leaves nothing") {
    const auto other = dir / "other.ply";
    colours.pop_back();
    CHECK_THROWS_WITH(io::write_mesh_ply(other, m.vertices, m.triangles, colours), Catch::Contains(other.string()));
    CHECK_FALSE(std::filesystem::exists(other));
  }
  SECTION("a missing folder is created, as io::write_file_atomic does for every output") {
    const auto nested = dir / "new" / "folder" / "mesh.ply";
    io::write_mesh_ply(nested, m.vertices, m.triangles, colours);
    CHECK(io::read_file(nested) == bytes);
  }
}
