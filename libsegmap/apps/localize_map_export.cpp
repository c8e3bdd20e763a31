// segmap-localize's map export: summary.yaml's lines of output::export_corrected_map.
#include "localize_map_export.hpp"

#include <sstream>

namespace segmap::app {

std::string map_export_yaml(const output::MapExportReport& r, const recognition::SegmentMap& map) {
  std::ostringstream y;
  y << "map_export: {file: map.ply, segments: " << r.segments << ", points: " << r.points;
  if (r.reconstruction)
    y << ", reconstruction_file: map_reconstruction.ply, reconstruction_points: " << r.reconstruction_points;
  if (r.mesh)
    y << ", mesh_file: map_mesh.ply, mesh_segments: " << r.mesh_segments << ", mesh_triangles: " << r.mesh_triangles;
  const auto rep = map.size_report();
  y << "}\nmap_raw_points_kB: " << rep.raw_point_bytes / 1000.0 << "\nmap_descriptors_kB: "
    << rep.descriptor_bytes / 1000.0 << "\nmap_compression: " << rep.compression() << "\n";
  return y.str();
}

}  // namespace segmap::app
