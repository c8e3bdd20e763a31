#pragma once
// A triangle mesh of a decoded segment: the isosurface of the occupancy-probability grid
// (the autoencoder's output) by marching tetrahedra (written for viewing by io::write_mesh_ply,
// io/cloud_export.hpp).
//
// Marching tetrahedra rather than marching cubes: every cube of 8 neighbouring samples is
// split into the 6 tetrahedra around its main diagonal, and a tetrahedron has only three
// kinds of sign pattern (none, one or two of its corners above the level), so the cases are
// derived in code instead of coming from a 256-entry table, and there are no ambiguous
// faces: the mesh is closed and consistently oriented for any field.

#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "segmap/description/preprocessing.hpp"

namespace segmap::description {

struct Mesh {
  std::vector<Eigen::Vector3f> vertices;
  /// Counter-clockwise seen from outside: the normal (v1 - v0) x (v2 - v0) points to lower values.
  std::vector<std::array<std::uint32_t, 3>> triangles;
};

/// Isosurface of the probability grid (cfg.cells() floats, layout of cell_index) at `level`,
/// in the aligned frame: sample (ix, iy, iz) sits at the cell centre that occupied_cell_centres
/// gives for it, for the voxel sides `scales`. A sample is inside when its value > level. The
/// grid is treated as padded by samples of value 0, so for level >= 0 the surface is closed
/// around the cells above the level. Vertices are linearly interpolated on the edges where the
/// field crosses the level and shared between the triangles using that edge, so each connected
/// part is a closed, oriented 2-manifold (triangles may have zero area where a sample equals the
/// level). A NaN sample counts as outside.
Mesh isosurface(const float* probabilities, const Eigen::Vector3f& scales, const PreprocessingConfig& cfg,
                float level = 0.5f);

/// Appends b to a (b's indices offset by a's vertex count), e.g. to put several segments in one file.
void append(Mesh& a, const Mesh& b);

}  // namespace segmap::description
