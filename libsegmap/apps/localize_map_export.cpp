// segmap-localize's map export (online mode): the segment map after SegMapSystem::finish(), which
// has moved it by the pose-graph correction, its reconstruction from the descriptors, and that reconstruction as a mesh.
#include "localize_map_export.hpp"

#include <array>
#include <numeric>
#include <sstream>
#include <unordered_map>

#include "segmap/description/isosurface.hpp"
#include "segmap/io/semantic_classes.hpp"
#include "segmap/segmentation/segment_export.hpp"

namespace segmap::app {


std::string export_corrected_map(const localization::SegMapSystem& system, const std::vector<std::size_t>& used,
                                 description::SegmentDescriber& describer,
                                 double threshold, std::size_t max_triangles, const std::filesystem::path& outdir,
                                 ViewerScene* viewer) {
  std::unordered_map<std::size_t, std::size_t> node_of_frame;
  for (std::size_t i = 0; i < used.size(); ++i) node_of_frame[used[i]] = i;
  const recognition::SegmentMap& map = system.map();
  std::vector<std::uint32_t> slots;
  for (std::uint32_t s = 0; s < map.slots(); ++s) {
    if (!map.alive(s) || map.points(s).empty()) continue;
    const auto it = node_of_frame.find(static_cast<std::size_t>(map.entry(s).frame));
    if (it == node_of_frame.end()) continue;
    slots.push_back(s);
  }
  std::vector<segmentation::ExportSegment> segs;
  std::size_t points = 0;
  for (std::size_t i = 0; i < slots.size(); ++i) {
    const auto& p = map.points(slots[i]);
    segs.push_back({static_cast<std::uint32_t>(map.id(slots[i])), p});
    points += p.size();
  }
  segmentation::write_segments(outdir / "map.ply", segs);
  std::vector<std::uint64_t> frames(used.begin(), used.end());
  if (viewer)
    for (std::uint32_t s : slots) viewer->segments.push_back(viewer_segment(map, s, frames));
  std::ostringstream y;
  y << "map_export: {file: map.ply, segments: " << segs.size() << ", points: " << points;
  if (describer.can_reconstruct() && !slots.empty()) {
    std::vector<const std::vector<Eigen::Vector3f>*> pts;
    DescriptorMatrix d(describer.dim(), static_cast<Eigen::Index>(slots.size()));
    for (std::size_t i = 0; i < slots.size(); ++i) {
      pts.push_back(&map.points(slots[i]));
      d.col(static_cast<Eigen::Index>(i)) = map.descriptor(slots[i]);
    }
    std::vector<description::Mesh> meshes;
    const auto rec = describer.reconstruct(pts, d, static_cast<float>(threshold), max_triangles > 0 ? &meshes : nullptr);
    std::vector<segmentation::ExportSegment> rsegs;
    std::size_t rec_points = 0;
    for (std::size_t i = 0; i < rec.size(); ++i) {
      const auto& e = map.entry(slots[i]);
      rsegs.push_back({static_cast<std::uint32_t>(e.id), rec[i]});
      rec_points += rec[i].size();
    }
    segmentation::write_segments(outdir / "map_reconstruction.ply", rsegs);
    y << ", reconstruction_file: map_reconstruction.ply, reconstruction_points: " << rec_points;
    if (!meshes.empty()) {
      // The largest segments first (ties by slot), while the triangle budget lasts.
      std::vector<std::size_t> order(meshes.size());
      std::iota(order.begin(), order.end(), std::size_t{0});
      std::stable_sort(order.begin(), order.end(),
                       [&](std::size_t a, std::size_t b) { return rec[a].size() > rec[b].size(); });
      description::Mesh mesh;
      std::vector<std::array<std::uint8_t, 3>> colours;
      std::size_t meshed = 0;
      for (std::size_t i : order) {
        if (meshes[i].triangles.empty()) continue;
        if (mesh.triangles.size() + meshes[i].triangles.size() > max_triangles) continue;
        description::append(mesh, meshes[i]);
        colours.resize(mesh.vertices.size(), segment_class_colour(map.entry(slots[i]).semantic_class));
        ++meshed;
      }
      description::write_mesh_ply(outdir / "map_mesh.ply", mesh, colours);
      y << ", mesh_file: map_mesh.ply, mesh_segments: " << meshed << ", mesh_triangles: " << mesh.triangles.size();
    }
    if (viewer)  // the segments just added, slot for slot: their decoded points and meshes
      for (std::size_t i = 0; i < rec.size(); ++i) {
        ViewerSegment& v = viewer->segments[viewer->segments.size() - rec.size() + i];
        v.reconstruction = std::move(rec[i]);
        if (i < meshes.size()) v.mesh = std::move(meshes[i]);
      }
  }
  const auto rep = map.size_report();
  y << "}\nmap_raw_points_kB: " << rep.raw_point_bytes / 1000.0 << "\nmap_descriptors_kB: "
    << rep.descriptor_bytes / 1000.0 << "\nmap_compression: " << rep.compression() << "\n";
  return y.str();
}

}  // namespace segmap::app
