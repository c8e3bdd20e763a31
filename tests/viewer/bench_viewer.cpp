// Benchmark (not a test; part of 'bench'): the viewer writer at the size of a real run. Reads what a
// segmap-localize online run exported (map.ply, map_reconstruction.ply, map_mesh.ply, poses_*.txt of --loc DIR),
// builds the viewer scene from them and times write_viewer into --out DIR (docs/viewer.md, "Size and speed").
//
//   bench_viewer --loc demo-out/loc --out /tmp/viewer [--set max_points=N ...]
#include <cstdio>
#include <cstring>
#include <iostream>
#include <limits>
#include <map>

#include <CLI/CLI.hpp>

#include "segmap/app/viewer_page.hpp"
#include "segmap/output/viewer.hpp"
#include "segmap/common/error.hpp"
#include "segmap/common/timing.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/io/kitti.hpp"

using namespace segmap;
namespace fs = std::filesystem;

namespace {

struct Ply {
  std::size_t vertices = 0, faces = 0;
  std::size_t header = 0;
  bool has_segment = false;
};

Ply header(const std::string& data, const fs::path& file) {
  Ply p;
  const auto end = data.find("end_header\n");
  if (end == std::string::npos) throw InputError(file.string() + ": no PLY header");
  p.header = end + 11;
  const std::string h = data.substr(0, end);
  std::sscanf(h.c_str() + h.find("element vertex"), "element vertex %zu", &p.vertices);
  if (h.find("element face") != std::string::npos) std::sscanf(h.c_str() + h.find("element face"), "element face %zu", &p.faces);
  p.has_segment = h.find("property uint segment") != std::string::npos;
  return p;
}

// Points of a segments PLY (x y z float, r g b uchar, segment uint), by segment id.
std::map<std::uint32_t, std::vector<Eigen::Vector3f>> read_segments(const fs::path& file) {
  std::map<std::uint32_t, std::vector<Eigen::Vector3f>> out;
  if (!fs::exists(file)) return out;
  const std::string d = io::read_file(file);
  const Ply p = header(d, file);
  if (!p.has_segment || d.size() < p.header + p.vertices * 19) throw InputError(file.string() + ": not a segments PLY");
  for (std::size_t i = 0; i < p.vertices; ++i) {
    const char* r = d.data() + p.header + i * 19;
    float xyz[3];
    std::uint32_t id;
    std::memcpy(xyz, r, 12);
    std::memcpy(&id, r + 15, 4);
    out[id].emplace_back(xyz[0], xyz[1], xyz[2]);
  }
  return out;
}

// The meshes of map_mesh.ply, in pieces of at least 20000 triangles. The file
// appends the segments' meshes, each with its own vertex range: a piece may end before triangle i when no triangle
// from i on uses a vertex of the triangles before it.
std::vector<description::Mesh> read_meshes(const fs::path& file) {
  std::vector<description::Mesh> out;
  if (!fs::exists(file)) return out;
  const std::string d = io::read_file(file);
  const Ply p = header(d, file);
  std::vector<Eigen::Vector3f> v(p.vertices);
  for (std::size_t i = 0; i < p.vertices; ++i) std::memcpy(v[i].data(), d.data() + p.header + i * 15, 12);
  std::vector<std::array<std::uint32_t, 3>> tris(p.faces);
  for (std::size_t i = 0; i < p.faces; ++i) std::memcpy(tris[i].data(), d.data() + p.header + p.vertices * 15 + i * 13 + 1, 12);
  std::vector<std::uint32_t> suffix_min(p.faces + 1, std::numeric_limits<std::uint32_t>::max());
  for (std::size_t i = p.faces; i-- > 0;) suffix_min[i] = std::min({suffix_min[i + 1], tris[i][0], tris[i][1], tris[i][2]});
  std::size_t first = 0;
  std::uint32_t lo = 0, hi = 0;
  for (std::size_t i = 0; i <= p.faces; ++i) {
    if (i > first && (i == p.faces || (suffix_min[i] > hi && i - first >= 20000))) {
      description::Mesh m;
      m.vertices.assign(v.begin() + lo, v.begin() + hi + 1);
      for (std::size_t k = first; k < i; ++k) m.triangles.push_back({tris[k][0] - lo, tris[k][1] - lo, tris[k][2] - lo});
      out.push_back(std::move(m));
      first = i;
    }
    if (i == p.faces) break;
    if (i == first) lo = suffix_min[i], hi = 0;
    hi = std::max({hi, tris[i][0], tris[i][1], tris[i][2]});
  }
  return out;
}

PoseList poses(const fs::path& file) { return fs::exists(file) ? io::read_poses(file) : PoseList{}; }

}  // namespace

int main(int argc, char** argv) {
  CLI::App cli{"Times the viewer writer on a segmap-localize run's exported map"};
  std::string loc, out;
  output::ViewerConfig cfg;
  cli.add_option("--loc", loc, "Output folder of a segmap-localize online run")->required();
  cli.add_option("--out", out, "Folder to write the viewer into")->required();
  cli.add_option("--max-points", cfg.max_points, "viewer.max_points")->capture_default_str();
  cli.add_option("--max-mesh-triangles", cfg.max_mesh_triangles, "viewer.max_mesh_triangles")->capture_default_str();
  CLI11_PARSE(cli, argc, argv);
  try {
    const auto t0 = Clock::now();
    auto map = read_segments(fs::path(loc) / "map.ply");
    auto rec = read_segments(fs::path(loc) / "map_reconstruction.ply");
    auto meshes = read_meshes(fs::path(loc) / "map_mesh.ply");
    output::ViewerScene scene;
    scene.title = "bench_viewer " + loc;
    // One trajectory, for the timeline: poses_optimized.txt is in the camera frame (not the map's velodyne frame).
    scene.corrected = poses(fs::path(loc) / "poses_optimized.txt");
    for (std::size_t i = 0; i < scene.corrected.size(); ++i) scene.frames.push_back(i);
    std::size_t k = 0;
    for (auto& [id, pts] : map) {
      output::ViewerSegment s;
      s.id = id;
      s.points = &pts;
      s.size = pts.size();
      Eigen::Vector3d c = Eigen::Vector3d::Zero();
      for (const auto& p : pts) c += p.cast<double>();
      s.centroid = c / double(pts.size());
      s.appear_scan = (k++ * scene.frames.size()) / std::max<std::size_t>(1, map.size());
      if (rec.count(id)) s.reconstruction = std::move(rec[id]);
      scene.segments.push_back(std::move(s));
    }
    for (std::size_t i = 0; i < meshes.size(); ++i) {
      output::ViewerSegment s;
      s.id = 1000000000ull + i;
      s.centroid = meshes[i].vertices.front().cast<double>();
      s.mesh = std::move(meshes[i]);
      scene.segments.push_back(std::move(s));
    }
    const double read_s = ms_since(t0) / 1000.0;
    const auto page = app::viewer_template_path();
    const fs::path tmpl = page.empty() ? fs::path(out) / "template.html" : page;
    if (page.empty()) io::write_file_atomic(tmpl, std::string("<html></html>\n"));
    const output::ViewerReport rep = output::write_viewer(scene, cfg, out, tmpl);
    std::printf("read_s: %.2f\n%s", read_s, rep.yaml().c_str());
  } catch (const std::exception& e) {
    std::cerr << "bench_viewer: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
