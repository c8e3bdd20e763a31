#include "segmap/description/isosurface.hpp"

#include <algorithm>
#include <cstring>
#include <string>
#include <utility>

#include "segmap/common/error.hpp"

namespace segmap::description {

namespace {

// Cube corners are 3-bit masks: bit 0 = +x, bit 1 = +y, bit 2 = +z. Every edge of the
// triangulation below joins a corner `lo` to lo | dir with dir a non-empty mask disjoint from
// lo, so an edge is keyed by its lower grid point and one of 7 directions.
struct EdgeRef {
  std::uint8_t lo;
  std::uint8_t dir;
};

// The triangles of one sign pattern of the 8 cube corners (bit c set = corner c inside).
struct CubeCase {
  int count = 0;
  EdgeRef tri[12][3];  // 6 tetrahedra, at most 2 triangles each
};

using Tet = std::array<int, 4>;

// The Kuhn triangulation: for each order (a, b, c) of the axes, the path 0 -> e_a ->
// e_a + e_b -> 7. All 6 tetrahedra share the diagonal 0-7 and, because every cube is split
// the same way, the two triangles a cube face is cut into match those of the neighbour.
std::array<Tet, 6> kuhn_tetrahedra() {
  std::array<Tet, 6> tets{};
  int axes[3] = {0, 1, 2};
  int n = 0;
  do {
    const int c1 = 1 << axes[0], c2 = c1 | (1 << axes[1]);
    tets[n++] = {0, c1, c2, 7};
  } while (std::next_permutation(axes, axes + 3));
  return tets;
}

// Sign of det(v1 - v0, v2 - v0, v3 - v0) for integer corners: +1 or -1 (never 0 here).
int orientation(const Tet& t) {
  int m[3][3];
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) m[r][k] = ((t[r + 1] >> k) & 1) - ((t[0] >> k) & 1);
  const int det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
                  m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
                  m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
  return det > 0 ? 1 : -1;
}

// +1 for an even permutation of (0, 1, 2, 3), -1 for an odd one.
int parity(const Tet& p) {
  int inversions = 0;
  for (int i = 0; i < 4; ++i)
    for (int j = i + 1; j < 4; ++j) inversions += p[i] > p[j];
  return inversions % 2 == 0 ? 1 : -1;
}

// The triangles of one tetrahedron for a sign pattern of its 4 corners (bit i = corner i
// inside), as pairs of corner numbers 0..3. The rule behind the orientation: for a positively
// oriented tetrahedron (p, q, r, s), the triangle cut from the edges p-q, p-r, p-s in that order
// has its normal pointing away from p, and the quad cut from p-r, p-s, q-s, q-r (p, q on one
// side) has its normal pointing towards r and s. Renumbering the corners by a permutation keeps
// that true when the permutation's parity times the tetrahedron's orientation is +1, and
// reverses it otherwise.
std::vector<std::array<std::pair<int, int>, 3>> tet_case(int sign, int mask) {
  std::vector<int> in, out;
  for (int i = 0; i < 4; ++i) ((mask >> i) & 1 ? in : out).push_back(i);
  std::vector<std::array<std::pair<int, int>, 3>> tris;
  if (in.size() == 1 || in.size() == 3) {
    // One corner alone on its side: a triangle around it, facing away from it when it is inside.
    const bool lone_inside = in.size() == 1;
    const int j = lone_inside ? in[0] : out[0];
    const auto& rest = lone_inside ? out : in;
    const Tet perm = {j, rest[0], rest[1], rest[2]};
    std::array<std::pair<int, int>, 3> t = {{{j, rest[0]}, {j, rest[1]}, {j, rest[2]}}};
    if ((sign * parity(perm) > 0) != lone_inside) std::swap(t[1], t[2]);
    tris.push_back(t);
  } else if (in.size() == 2) {
    const int a = in[0], b = in[1], c = out[0], d = out[1];
    std::array<std::pair<int, int>, 4> q = {{{a, c}, {a, d}, {b, d}, {b, c}}};
    if (sign * parity({a, b, c, d}) < 0) std::reverse(q.begin(), q.end());
    tris.push_back({q[0], q[1], q[2]});
    tris.push_back({q[0], q[2], q[3]});
  }
  return tris;
}

// The 256 cube cases, derived from the tetrahedron cases at first use.
const std::array<CubeCase, 256>& cube_cases() {
  static const std::array<CubeCase, 256> cases = [] {
    std::array<CubeCase, 256> all{};
    const auto tets = kuhn_tetrahedra();
    for (int m = 0; m < 256; ++m) {
      CubeCase& cc = all[m];
      for (const Tet& t : tets) {
        int tmask = 0;
        for (int i = 0; i < 4; ++i) tmask |= ((m >> t[i]) & 1) << i;
        for (const auto& tri : tet_case(orientation(t), tmask)) {
          for (int v = 0; v < 3; ++v) {
            // Corners along a Kuhn path only gain bits, so the lower one is a subset of the other.
            const int lo = t[std::min(tri[v].first, tri[v].second)];
            const int hi = t[std::max(tri[v].first, tri[v].second)];
            cc.tri[cc.count][v] = {static_cast<std::uint8_t>(lo), static_cast<std::uint8_t>(hi ^ lo)};
          }
          ++cc.count;
        }
      }
    }
    return all;
  }();
  return cases;
}

// The grid with one layer of zero samples around it, and the sample positions per axis.
struct PaddedGrid {
  int n[3] = {0, 0, 0};  // samples per axis, padding included
  std::vector<float> values;
  std::vector<float> coord[3];

  std::size_t index(int i, int j, int k) const {
    return (static_cast<std::size_t>(i) * n[1] + j) * n[2] + k;
  }
};

PaddedGrid pad(const float* probabilities, const Eigen::Vector3f& scales, const PreprocessingConfig& cfg) {
  PaddedGrid g;
  const int cells[3] = {cfg.grid_x, cfg.grid_y, cfg.grid_z};
  for (int a = 0; a < 3; ++a) {
    g.n[a] = cells[a] + 2;
    // The same expression as occupied_cell_centres, so that the mesh lines up with those points.
    const float half = 0.5f * static_cast<float>(cells[a]);
    for (int i = -1; i <= cells[a]; ++i)
      g.coord[a].push_back((static_cast<float>(i) + 0.5f - half) * scales[a]);
  }
  g.values.assign(static_cast<std::size_t>(g.n[0]) * g.n[1] * g.n[2], 0.f);
  for (int x = 0; x < cfg.grid_x; ++x)
    for (int y = 0; y < cfg.grid_y; ++y)
      std::memcpy(&g.values[g.index(x + 1, y + 1, 1)], probabilities + cell_index(cfg, x, y, 0),
                  sizeof(float) * static_cast<std::size_t>(cfg.grid_z));
  return g;
}

// Builds the mesh slab by slab along x: a first pass finds each cube's sign pattern (and so the
// exact triangle count), the second emits the triangles of the cubes the surface crosses. An
// edge's vertex is made by the first triangle that needs it and found again through the edge's
// lower grid point and direction. Cubes of slab i only use edges whose lower point is at x = i
// or i + 1, so two slabs of that map are enough: small enough to stay in cache.
class Extractor {
 public:
  Extractor(const PaddedGrid& g, float level) : g_(g), level_(level) {
    const std::size_t slab = static_cast<std::size_t>(g.n[1]) * g.n[2] * 7;
    for (auto& s : slab_) s.resize(slab);
  }

  Mesh run() {
    const auto& cases = cube_cases();
    std::size_t triangles = 0;
    const std::vector<Cube> crossed = crossed_cubes(cases, triangles);
    if (crossed.empty()) return {};
    mesh_.triangles.reserve(triangles);
    // Every vertex of a closed manifold is in at least 3 triangles, so there are at most as many
    // vertices as triangles (about half as many on large surfaces; pages never written cost nothing).
    mesh_.vertices.reserve(triangles);
    int slab = -2;  // x of the cubes emitted last
    for (const Cube& c : crossed) {
      if (c.i != slab) {
        // Points at x = i + 1 are new; those at x = i too unless cubes at x = i - 1 were emitted.
        std::fill(slab_[(c.i + 1) & 1].begin(), slab_[(c.i + 1) & 1].end(), kNone);
        if (c.i != slab + 1) std::fill(slab_[c.i & 1].begin(), slab_[c.i & 1].end(), kNone);
        slab = c.i;
      }
      const CubeCase& cc = cases[c.mask];
      for (int t = 0; t < cc.count; ++t)
        mesh_.triangles.push_back({vertex(c.i, c.j, c.k, cc.tri[t][0]), vertex(c.i, c.j, c.k, cc.tri[t][1]),
                                   vertex(c.i, c.j, c.k, cc.tri[t][2])});
    }
    return std::move(mesh_);
  }

 private:
  static constexpr std::uint32_t kNone = ~std::uint32_t{0};

  struct Cube {
    std::uint16_t i, j, k;  // lowest corner in the padded grid (sides <= 258)
    std::uint8_t mask;      // bit c: corner c is inside
  };

  // The cubes with corners on both sides, in x-slab order, and their number of triangles. Most
  // cubes are not crossed, so this pass is kept to a few byte operations per cube.
  std::vector<Cube> crossed_cubes(const std::array<CubeCase, 256>& cases, std::size_t& triangles) const {
    std::vector<std::uint8_t> inside(g_.values.size());
    // Local pointers: a byte store may alias anything, and would stop the loop from vectorizing.
    const float* values = g_.values.data();
    std::uint8_t* in = inside.data();
    const float level = level_;
    for (std::size_t p = 0; p < inside.size(); ++p) in[p] = values[p] > level;  // NaN: outside
    std::vector<Cube> crossed;
    for (int i = 0; i + 1 < g_.n[0]; ++i)
      for (int j = 0; j + 1 < g_.n[1]; ++j) {
        // The four sample rows along z at the cube's x-y corners 0 (+0), 1 (+x), 2 (+y), 3 (+x+y).
        const std::uint8_t* r0 = &inside[g_.index(i, j, 0)];
        const std::uint8_t* r1 = &inside[g_.index(i + 1, j, 0)];
        const std::uint8_t* r2 = &inside[g_.index(i, j + 1, 0)];
        const std::uint8_t* r3 = &inside[g_.index(i + 1, j + 1, 0)];
        auto square = [&](int k) { return r0[k] | r1[k] << 1 | r2[k] << 2 | r3[k] << 3; };
        int below = square(0);
        for (int k = 0; k + 1 < g_.n[2]; ++k) {
          const int above = square(k + 1), mask = below | above << 4;  // corners 4..7 are at z + 1
          below = above;
          if (mask == 0 || mask == 255) continue;
          crossed.push_back({static_cast<std::uint16_t>(i), static_cast<std::uint16_t>(j),
                             static_cast<std::uint16_t>(k), static_cast<std::uint8_t>(mask)});
          triangles += static_cast<std::size_t>(cases[mask].count);
        }
      }
    return crossed;
  }

  std::uint32_t vertex(int i, int j, int k, EdgeRef e) {
    const int p[3] = {i + (e.lo & 1), j + ((e.lo >> 1) & 1), k + ((e.lo >> 2) & 1)};
    std::uint32_t& slot = slab_[p[0] & 1][(static_cast<std::size_t>(p[1]) * g_.n[2] + p[2]) * 7 + (e.dir - 1)];
    if (slot != kNone) return slot;
    const int d[3] = {e.dir & 1, (e.dir >> 1) & 1, (e.dir >> 2) & 1};
    const float f0 = g_.values[g_.index(p[0], p[1], p[2])];
    const float f1 = g_.values[g_.index(p[0] + d[0], p[1] + d[1], p[2] + d[2])];
    float t = (level_ - f0) / (f1 - f0);
    if (!(t >= 0.f && t <= 1.f)) t = 0.5f;  // only with a NaN sample
    Eigen::Vector3f v;
    for (int ax = 0; ax < 3; ++ax) {
      const float c0 = g_.coord[ax][p[ax]];
      v[ax] = d[ax] ? c0 + t * (g_.coord[ax][p[ax] + 1] - c0) : c0;
    }
    slot = static_cast<std::uint32_t>(mesh_.vertices.size());
    mesh_.vertices.push_back(v);
    return slot;
  }

  const PaddedGrid& g_;
  float level_;
  std::vector<std::uint32_t> slab_[2];  // per (y, z, direction) of points at even / odd x: vertex or kNone
  Mesh mesh_;
};

}  // namespace

Mesh isosurface(const float* probabilities, const Eigen::Vector3f& scales, const PreprocessingConfig& cfg,
                float level) {
  if (cfg.grid_x <= 0 || cfg.grid_y <= 0 || cfg.grid_z <= 0) return {};
  // Crossed cubes are listed with 16-bit coordinates (the configured sides are at most 256).
  if (std::max({cfg.grid_x, cfg.grid_y, cfg.grid_z}) > 65000)
    throw ConfigError("isosurface: grid sides " + std::to_string(cfg.grid_x) + " x " + std::to_string(cfg.grid_y) +
                      " x " + std::to_string(cfg.grid_z) + " are too large (at most 65000)");
  const PaddedGrid g = pad(probabilities, scales, cfg);
  return Extractor(g, level).run();
}

void append(Mesh& a, const Mesh& b) {
  const auto offset = static_cast<std::uint32_t>(a.vertices.size());
  a.vertices.insert(a.vertices.end(), b.vertices.begin(), b.vertices.end());
  a.triangles.reserve(a.triangles.size() + b.triangles.size());
  for (const auto& t : b.triangles) a.triangles.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
}

}  // namespace segmap::description
