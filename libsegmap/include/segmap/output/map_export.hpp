#pragma once
// The online run's corrected map as files for viewing, after SegMapSystem::finish() (which has moved
// the map into the corrected frame): map.ply (every map segment's points, coloured by segment) and,
// when the describer can reconstruct, map_reconstruction.ply (the same segments decoded from their
// descriptors) and map_mesh.ply (their isosurfaces coloured by semantic class, the largest segments
// first while a triangle budget lasts).

#include <cstddef>
#include <filesystem>
#include <vector>

#include "segmap/localization/segmap_system.hpp"
#include "segmap/output/viewer.hpp"

namespace segmap::output {

/// What export_corrected_map wrote.
struct MapExportReport {
  std::size_t segments = 0, points = 0;  ///< map.ply
  bool reconstruction = false;           ///< map_reconstruction.ply written
  std::size_t reconstruction_points = 0;
  bool mesh = false;  ///< map_mesh.ply written
  std::size_t mesh_segments = 0, mesh_triangles = 0;
};

/// Writes the files into `outdir`: the live map segments with points whose frame is a pose-graph
/// node (`used[i]` is the frame of node i); decoded at `threshold` (SegmentDescriber::reconstruct),
/// meshes of at most `max_triangles` (0: no mesh). With `viewer`, appends the exported segments to its
/// scene (points by pointer into the system's map, with their reconstruction and mesh).
MapExportReport export_corrected_map(const localization::SegMapSystem& system, const std::vector<std::size_t>& used,
                                     description::SegmentDescriber& describer, double threshold,
                                     std::size_t max_triangles, const std::filesystem::path& outdir,
                                     ViewerScene* viewer = nullptr);

}  // namespace segmap::output
