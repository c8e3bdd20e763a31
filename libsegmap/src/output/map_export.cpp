// The online run's corrected map as PLY files (output/map_export.hpp).
#include "segmap/output/map_export.hpp"

#include <algorithm>
#include <array>
#include <numeric>
#include <unordered_map>

#include "segmap/description/isosurface.hpp"
#include "segmap/io/cloud_export.hpp"
#include "segmap/io/semantic_classes.hpp"

namespace segmap::output {

MapExportReport export_corrected_map(const localization::SegMapSystem& system, const std::vector<std::size_t>& used,
                                     description::SegmentDescriber& describer, double threshold,
                                     std::size_t max_triangles, const std::filesystem::path& outdir,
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
  MapExportReport out;
  std::vector<io::ExportSegment> segs;
  for (std::size_t i = 0; i < slots.size(); ++i) {
    const auto& p = map.points(slots[i]);
    segs.push_back({static_cast<std::uint32_t>(map.id(slots[i])), p});
    out.points += p.size();
  }
  io::write_segments(outdir / "map.ply", segs);
  out.segments = segs.size();
  std::vector<std::uint64_t> frames(used.begin(), used.end());
  if (viewer)
    for (std::uint32_t s : slots) viewer->segments.push_back(viewer_segment(map, s, frames));
  if (describer.can_reconstruct() && !slots.empty()) {
    std::vector<const std::vector<Eigen::Vector3f>*> pts;
    DescriptorMatrix d(describer.dim(), static_cast<Eigen::Index>(slots.size()));
    for (std::size_t i = 0; i < slots.size(); ++i) {
      pts.push_back(&map.points(slots[i]));
      d.col(static_cast<Eigen::Index>(i)) = map.descriptor(slots[i]);
    }
    std::vector<description::Mesh> meshes;
    const auto rec = describer.reconstruct(pts, d, static_cast<float>(threshold), max_triangles > 0 ? &meshes : nullptr);
    std::vector<io::ExportSegment> rsegs;

    for (std::size_t i = 0; i < rec.size(); ++i) {
      const auto& e = map.entry(slots[i]);
      rsegs.push_back({static_cast<std::uint32_t>(e.id), rec[i]});
      out.reconstruction_points += rec[i].size();
    }
    io::write_segments(outdir / "map_reconstruction.ply", rsegs);
    out.reconstruction = true;
    if (!meshes.empty()) {
      // The largest segments first (ties by slot), while the triangle budget lasts.
      std::vector<std::size_t> order(meshes.size());
      std::iota(order.begin(), order.end(), std::size_t{0});
      std::stable_sort(order.begin(), order.end(),
                       [&](std::size_t a, std::size_t b) { return rec[a].size() > rec[b].size(); });
      description::Mesh mesh;
      std::vector<std::array<std::uint8_t, 3>> colours;

      for (std::size_t i : order) {
        if (meshes[i].triangles.empty()) continue;
        if (mesh.triangles.size() + meshes[i].triangles.size() > max_triangles) continue;
        description::append(mesh, meshes[i]);
        colours.resize(mesh.vertices.size(), segment_class_colour(map.entry(slots[i]).semantic_class));
        ++out.mesh_segments;
      }
      io::write_mesh_ply(outdir / "map_mesh.ply", mesh.vertices, mesh.triangles, colours);
      out.mesh = true;
      out.mesh_triangles = mesh.triangles.size();
    }
    if (viewer)  // the segments just added, slot for slot: their decoded points and meshes
      for (std::size_t i = 0; i < rec.size(); ++i) {
        ViewerSegment& v = viewer->segments[viewer->segments.size() - rec.size() + i];
        v.reconstruction = std::move(rec[i]);
        if (i < meshes.size()) v.mesh = std::move(meshes[i]);
      }
  }
  return out;
}

}  // namespace segmap::output
