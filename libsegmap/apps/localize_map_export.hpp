#pragma once
// segmap-localize's map export (online mode).

#include <filesystem>
#include <string>
#include <vector>

#include "segmap/localization/segmap_system.hpp"
#include "localize_viewer.hpp"

namespace segmap::app {

/// After system.finish() (which has moved the map into the corrected frame): writes map.ply (every
/// map segment's points) and, when the describer
/// can reconstruct, map_reconstruction.ply (the same segments decoded from their descriptors at
/// `threshold`) and map_mesh.ply (their isosurfaces, coloured by semantic class, at most
/// `max_triangles`, the largest segments first; 0: no mesh). `used[i]` is the frame of pose-graph
/// node i. With `viewer`, appends the exported segments to its scene (points by pointer into the system's map,
/// with their reconstruction and mesh). Returns the summary.yaml lines.
std::string export_corrected_map(const localization::SegMapSystem& system, const std::vector<std::size_t>& used,
                                 description::SegmentDescriber& describer,
                                 double threshold, std::size_t max_triangles, const std::filesystem::path& outdir,
                                 ViewerScene* viewer = nullptr);

}  // namespace segmap::app
