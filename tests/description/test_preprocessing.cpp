// Preprocessing of the CNN input: alignment invariance, the flip rule, the scale rule, voxelization.

#include <algorithm>
#include <cmath>
#include <random>

#include <Eigen/Geometry>
#include <catch2/catch.hpp>

#include "segmap/common/error.hpp"
#include "segmap/description/preprocessing.hpp"

using namespace segmap;
using namespace segmap::description;

namespace {

// An L-shaped, asymmetric segment: a long wall with a short wing on one side, so the flip
// rule has a clear answer.
std::vector<Eigen::Vector3f> l_shape(std::mt19937& rng, Eigen::Vector3f offset = Eigen::Vector3f::Zero()) {
  std::uniform_real_distribution<float> u(0.f, 1.f);
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i < 3000; ++i) pts.emplace_back(8.f * u(rng), 0.3f * u(rng), 2.5f * u(rng));
  for (int i = 0; i < 600; ++i) pts.emplace_back(0.3f * u(rng), -2.f * u(rng), 2.5f * u(rng));
  for (auto& p : pts) p += offset;
  return pts;
}

std::vector<Eigen::Vector3f> rotate_z(const std::vector<Eigen::Vector3f>& pts, double yaw) {
  const Eigen::Matrix3f r = Eigen::AngleAxisf(static_cast<float>(yaw), Eigen::Vector3f::UnitZ()).toRotationMatrix();
  std::vector<Eigen::Vector3f> out;
  for (const auto& p : pts) out.push_back(r * p);
  return out;
}

std::size_t differing(const std::vector<float>& a, const std::vector<float>& b) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < a.size(); ++i) n += a[i] != b[i];
  return n;
}

std::size_t occupied(const std::vector<float>& a) {
  std::size_t n = 0;
  for (float v : a) n += v > 0.5f;
  return n;
}

}  // namespace

TEST_CASE("a segment rotated about z and moved gives the same grid after alignment", "[description]") {
  std::mt19937 rng(3);
  const auto pts = l_shape(rng);
  PreprocessingConfig cfg;
  const auto ref = voxelize_segment(pts, cfg);
  REQUIRE(occupied(ref.occupancy) > 50);
  for (double yaw : {0.3, 1.2, 2.0, 3.1, -0.7, -2.5}) {
    auto moved = rotate_z(pts, yaw);
    for (auto& p : moved) p += Eigen::Vector3f(12.f, -40.f, 3.f);
    const auto g = voxelize_segment(moved, cfg);
    // Float rounding can move a point that sits exactly on a cell boundary: allow a handful.
    CHECK(differing(ref.occupancy, g.occupancy) <= occupied(ref.occupancy) / 100 + 2);
    CHECK((g.scales - ref.scales).norm() < 1e-4f);
  }
}

TEST_CASE("the flip rule puts more points in the lower half along y", "[description]") {
  std::mt19937 rng(5);
  const auto pts = l_shape(rng);
  for (double yaw : {0.0, M_PI / 2, M_PI, -2.0}) {
    const auto rotated = rotate_z(pts, yaw);
    const auto aligned = apply_alignment(rotated, compute_alignment(rotated));
    float lo = 1e9f, hi = -1e9f, xlo = 1e9f, xhi = -1e9f;
    for (const auto& p : aligned) {
      lo = std::min(lo, p.y());
      hi = std::max(hi, p.y());
      xlo = std::min(xlo, p.x());
      xhi = std::max(xhi, p.x());
    }
    const float mid = 0.5f * (lo + hi);
    int below = 0, above = 0;
    for (const auto& p : aligned) (p.y() < mid ? below : above) += p.y() != mid;
    CHECK(below > above);
    // Major axis on x: the 8 m wall lies along x.
    CHECK(xhi - xlo > 7.5f);
    CHECK(hi - lo < 2.6f);
  }
}

TEST_CASE("the alignment is a rotation (no mirror), applied about the centroid", "[description]") {
  std::mt19937 rng(6);
  const auto pts = l_shape(rng, {5.f, 5.f, 1.f});
  const auto a = compute_alignment(pts);
  const auto aligned = apply_alignment(pts, a);
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : aligned) c += p.cast<double>();
  CHECK((c / static_cast<double>(aligned.size())).norm() < 1e-4);
  // Distances are kept and the cross product sign is kept (det +1).
  const Eigen::Vector3f e1 = pts[10] - pts[0], e2 = pts[3500] - pts[0];
  const Eigen::Vector3f f1 = aligned[10] - aligned[0], f2 = aligned[3500] - aligned[0];
  CHECK(std::abs(e1.norm() - f1.norm()) < 1e-4f);
  CHECK(std::abs(e1.cross(e2).z() - f1.cross(f2).z()) < 1e-3f);
}

TEST_CASE("voxel sides follow max(extent / cells, min_voxel_m)", "[description]") {
  PreprocessingConfig cfg;  // 32 x 32 x 16, 0.1 m
  std::vector<Eigen::Vector3f> box;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  // 9.6 m x 1 m x 4.8 m box, already aligned (x longest, symmetric in y).
  for (int i = 0; i < 4000; ++i) box.emplace_back(9.6f * u(rng), 1.0f * u(rng), 4.8f * u(rng));
  box.emplace_back(0.f, 0.f, 0.f);
  box.emplace_back(9.6f, 1.f, 4.8f);
  cfg.align = false;
  const auto g = voxelize_segment(box, cfg);
  CHECK(g.scales.x() == Approx(9.6 / 32).epsilon(1e-4));
  CHECK(g.scales.y() == Approx(0.1).epsilon(1e-6));  // 1 m / 32 < 0.1 m
  CHECK(g.scales.z() == Approx(4.8 / 16).epsilon(1e-4));

  cfg.grid_x = 16;
  cfg.grid_y = 8;
  cfg.grid_z = 8;
  cfg.min_voxel_m = 0.25;
  const auto h = voxelize_segment(box, cfg);
  CHECK(h.occupancy.size() == 16u * 8u * 8u);
  CHECK(h.scales.x() == Approx(9.6 / 16).epsilon(1e-4));
  CHECK(h.scales.y() == Approx(0.25).epsilon(1e-6));
  CHECK(h.scales.z() == Approx(4.8 / 8).epsilon(1e-4));
}

TEST_CASE("voxelization centres the grid on the centroid and marks exactly the occupied cells", "[description]") {
  PreprocessingConfig cfg;
  cfg.grid_x = cfg.grid_y = cfg.grid_z = 8;
  cfg.min_voxel_m = 1.0;
  cfg.align = false;
  // Symmetric points: centroid at the origin; with 1 m cells point (0.5, 0.5, 0.5) is in cell (4,4,4).
  const std::vector<Eigen::Vector3f> pts = {{0.5f, 0.5f, 0.5f}, {-0.5f, -0.5f, -0.5f}, {2.5f, -1.5f, 0.5f},
                                            {-2.5f, 1.5f, -0.5f}};
  const auto g = voxelize_segment(pts, cfg);
  CHECK(occupied(g.occupancy) == 4);
  CHECK(g.occupancy[cell_index(cfg, 4, 4, 4)] == 1.f);
  CHECK(g.occupancy[cell_index(cfg, 3, 3, 3)] == 1.f);
  CHECK(g.occupancy[cell_index(cfg, 6, 2, 4)] == 1.f);
  CHECK(g.occupancy[cell_index(cfg, 1, 5, 3)] == 1.f);
}

TEST_CASE("grids that the CNN cannot pool are rejected, empty segments are harmless", "[description]") {
  PreprocessingConfig cfg;
  cfg.grid_z = 10;
  CHECK_THROWS_AS(check_preprocessing(cfg), ConfigError);
  cfg.grid_z = 16;
  CHECK_NOTHROW(check_preprocessing(cfg));
  const auto g = voxelize_segment({}, cfg);
  CHECK(occupied(g.occupancy) == 0);
  CHECK(g.scales.x() == Approx(0.1));
}

TEST_CASE("occupied cell centres and undo_alignment invert the voxelization", "[description]") {
  std::mt19937 rng(5);
  const auto pts = l_shape(rng, Eigen::Vector3f(30.f, -12.f, 1.f));
  const PreprocessingConfig cfg;
  const Alignment a = compute_alignment(pts, true);
  const auto aligned = apply_alignment(pts, a);
  // undo_alignment is the exact inverse of apply_alignment.
  const auto back = undo_alignment(aligned, a);
  REQUIRE(back.size() == pts.size());
  double worst = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) worst = std::max(worst, double((back[i] - pts[i]).norm()));
  CHECK(worst < 1e-4);

  const VoxelGrid g = voxelize_segment(pts, cfg);
  const auto centres = occupied_cell_centres(g.occupancy.data(), g.scales, cfg);
  CHECK(centres.size() == occupied(g.occupancy));
  // Oracle: every point lies within half a voxel side (per axis) of some occupied cell centre, and
  // every centre has a point within half a side: the cell-centre convention matches voxelize_aligned.
  auto near = [&](const Eigen::Vector3f& p, const Eigen::Vector3f& c) {
    return ((p - c).cwiseAbs().array() <= 0.5f * g.scales.array() + 1e-4f).all();
  };
  // Points outside the grid (the centroid is off the box middle) are dropped by the voxelization.
  const Eigen::Vector3f half(0.5f * cfg.grid_x, 0.5f * cfg.grid_y, 0.5f * cfg.grid_z);
  auto inside = [&](const Eigen::Vector3f& p) {
    return ((p.array() / g.scales.array()).abs() < half.array() - 1e-3f).all();
  };
  std::size_t points_inside = 0, points_covered = 0, centres_covered = 0;
  for (const auto& p : aligned) {
    if (!inside(p)) continue;
    ++points_inside;
    points_covered += std::any_of(centres.begin(), centres.end(), [&](const auto& c) { return near(p, c); });
  }
  for (const auto& c : centres)
    centres_covered += std::any_of(aligned.begin(), aligned.end(), [&](const auto& p) { return near(p, c); });
  CHECK(points_inside > aligned.size() / 2);
  CHECK(points_covered == points_inside);
  CHECK(centres_covered == centres.size());
  // Threshold: nothing above 1, everything above -1.
  CHECK(occupied_cell_centres(g.occupancy.data(), g.scales, cfg, 1.0f).empty());
  CHECK(occupied_cell_centres(g.occupancy.data(), g.scales, cfg, -1.0f).size() == cfg.cells());
}
