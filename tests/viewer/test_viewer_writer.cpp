// The browser viewer's writer (output/viewer.hpp, docs/viewer.md) on small synthetic scenes:
// what the data files hold decodes back to the points, reconstructions, meshes, trajectories and closures
// written; the level-of-detail rule keeps each layer within its budget, uniformly and deterministically.
#include <fstream>
#include <map>
#include <random>
#include <set>

#include <catch2/catch.hpp>
#include <yaml-cpp/yaml.h>

#include "segmap/output/viewer.hpp"
#include "segmap/common/error.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/io/kitti.hpp"
#include "synthetic_drive.hpp"
#include "test_support.hpp"

using namespace segmap;
using namespace segmap::output;
namespace fs = std::filesystem;

namespace {

// The argument of `segmapViewer.<call>(...)` in a data file, parsed (JSON is YAML's flow style).
YAML::Node data_call(const fs::path& file, const std::string& call) {
  const std::string js = io::read_file(file);
  const std::string head = "segmapViewer." + call + "(";
  REQUIRE(js.rfind(head, 0) == 0);
  const auto end = js.rfind(");");
  REQUIRE(end != std::string::npos);
  return YAML::Load(js.substr(head.size(), end - head.size()));
}

template <class T>
std::vector<T> decoded(const YAML::Node& n) {
  const std::vector<std::uint8_t> bytes = base64_decode(n.as<std::string>());
  REQUIRE(bytes.size() % sizeof(T) == 0);
  std::vector<T> out(bytes.size() / sizeof(T));
  if (!bytes.empty()) std::memcpy(out.data(), bytes.data(), bytes.size());
  return out;
}

std::vector<std::size_t> sizes(const YAML::Node& n) { return n.as<std::vector<std::size_t>>(); }

// A small scene: segments of random points along a road, some with a reconstruction and a mesh.
struct Synthetic {
  std::vector<std::vector<Eigen::Vector3f>> points;
  ViewerScene scene;

  explicit Synthetic(std::size_t segments = 12, unsigned seed = 5) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-1.f, 1.f);
    points.resize(segments);
    for (std::size_t s = 0; s < segments; ++s) {
      const Eigen::Vector3f c(1000.f + 7.f * float(s), -2500.f + 3.f * float(s), 1.f + float(s % 3));
      const std::size_t n = 50 + 37 * s;
      for (std::size_t i = 0; i < n; ++i) points[s].push_back(c + Eigen::Vector3f(u(rng), u(rng), u(rng)));
    }
    for (std::size_t i = 0; i < 20; ++i) {
      scene.frames.push_back(2 * i);
      Pose p = Pose::Identity();
      p.translation() = Eigen::Vector3d(1000.0 + 4.0 * double(i), -2500.0 + 2.0 * double(i), 0.0);
      scene.corrected.push_back(p);
      p.translation().y() += 0.5;
      scene.odometry.push_back(p);
      p.translation().y() -= 1.0;
      scene.ground_truth.push_back(p);
    }
    for (std::size_t s = 0; s < segments; ++s) {
      ViewerSegment v;
      v.id = 100 + 3 * s;
      v.semantic_class = int(s % 4) - 1;
      v.frame = 2 * s + 4;
      v.observed_frames = {2 * s, 2 * s + 2, 2 * s + 4};
      v.appear_scan = (segments - s) % 7;  // not in id order
      v.points = &points[s];
      v.size = points[s].size();
      Eigen::Vector3d c = Eigen::Vector3d::Zero();
      for (const auto& p : points[s]) c += p.cast<double>();
      v.centroid = c / double(points[s].size());
      if (s % 2 == 0)
        for (std::size_t i = 0; i < points[s].size(); i += 2) v.reconstruction.push_back(points[s][i] + Eigen::Vector3f(0, 0, 0.1f));
      if (s % 3 == 0) {  // a tetrahedron
        const Eigen::Vector3f c0 = points[s][0];
        v.mesh.vertices = {c0, c0 + Eigen::Vector3f(1, 0, 0), c0 + Eigen::Vector3f(0, 1, 0), c0 + Eigen::Vector3f(0, 0, 1)};
        v.mesh.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
      }
      scene.segments.push_back(std::move(v));
    }
    for (std::size_t k = 0; k < 3; ++k) {
      ViewerClosure c;
      c.scan = 15 - 4 * k;  // not in scan order
      c.query_frame = scene.frames[c.scan];
      c.anchor_frame = scene.frames[k];
      c.from = scene.corrected[c.scan].translation();
      c.to = scene.corrected[k].translation();
      c.error_m = k == 1 ? -1.0 : 0.25 * double(k + 1);
      c.inliers = 7 + k;
      scene.closures.push_back(c);
    }
    scene.title = "synthetic <run> \"one\"";
  }
};

struct Written {
  YAML::Node scene;
  std::vector<YAML::Node> chunks;
};

Written read_back(const fs::path& dir) {
  Written w;
  w.scene = data_call(dir / "data/scene.js", "scene");
  for (std::size_t i = 0; i < w.scene["chunks"].as<std::size_t>(); ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "%04zu.js", i);
    w.chunks.push_back(data_call(dir / "data" / name, "chunk"));
    CHECK(w.chunks.back()["index"].as<std::size_t>() == i);
  }
  return w;
}

fs::path dummy_template(const test::TempDir& tmp) {
  const fs::path p = tmp / "template.html";
  test::write_text(p, "<html>template</html>\n");
  return p;
}

}  // namespace

TEST_CASE("base64 round-trips every length and rejects what is not base64", "[viewer]") {
  std::mt19937 rng(3);
  for (std::size_t n = 0; n < 40; ++n) {
    std::vector<std::uint8_t> bytes(n);
    for (auto& b : bytes) b = static_cast<std::uint8_t>(rng());
    const std::string text = base64_encode(bytes.data(), bytes.size());
    CHECK(text.size() == (n + 2) / 3 * 4);
    CHECK(base64_decode(text) == bytes);
  }
  CHECK(base64_encode("Man", 3) == "TWFu");
  CHECK(base64_encode("Ma", 2) == "TWE=");
  CHECK_THROWS_AS(base64_decode("abc"), InputError);
  CHECK_THROWS_AS(base64_decode("ab!d"), InputError);
  CHECK_THROWS_AS(base64_decode("a=bc"), InputError);
}

TEST_CASE("lod_sample: k distinct sorted indices, the same for the same seed and key, uniform", "[viewer]") {
  const auto a = lod_sample(1000, 100, 1, 42);
  REQUIRE(a.size() == 100);
  CHECK(std::is_sorted(a.begin(), a.end()));
  CHECK(std::set<std::uint32_t>(a.begin(), a.end()).size() == 100);
  CHECK(a.back() < 1000);
  CHECK(lod_sample(1000, 100, 1, 42) == a);
  CHECK(lod_sample(1000, 100, 2, 42) != a);
  CHECK(lod_sample(1000, 100, 1, 43) != a);
  CHECK(lod_sample(10, 10, 1, 1).size() == 10);
  CHECK(lod_sample(10, 25, 1, 1).size() == 10);
  CHECK(lod_sample(10, 0, 1, 1).empty());
  // Every index is about equally likely: 2000 draws of 10 of 50, each index expected 400 times.
  std::vector<int> hits(50, 0);
  for (std::uint64_t key = 0; key < 2000; ++key)
    for (std::uint32_t i : lod_sample(50, 10, 7, key)) ++hits[i];
  for (int h : hits) CHECK(std::abs(h - 400) < 100);  // > 5 standard deviations (sd ~ 18)
}

TEST_CASE("lod_keep_counts: all under the budget, floor(n * budget / total) above it", "[viewer]") {
  CHECK(lod_keep_counts({10, 20, 30}, 60) == std::vector<std::size_t>{10, 20, 30});
  CHECK(lod_keep_counts({10, 20, 30}, 1000) == std::vector<std::size_t>{10, 20, 30});
  CHECK(lod_keep_counts({10, 20, 30}, 30) == std::vector<std::size_t>{5, 10, 15});
  const auto k = lod_keep_counts({7, 13, 1, 1000000}, 1000);
  CHECK(k == std::vector<std::size_t>{0, 0, 0, 999});
}

TEST_CASE("write_viewer: the data files decode back to exactly what was written", "[viewer]") {
  test::TempDir tmp("segmap-viewer");
  const Synthetic syn;
  ViewerConfig cfg;
  cfg.chunk_points = 1000;  // several parts
  const ViewerReport rep = write_viewer(syn.scene, cfg, tmp / "viewer", dummy_template(tmp));
  CHECK(io::read_file(tmp / "viewer/index.html") == "<html>template</html>\n");
  const Written w = read_back(tmp / "viewer");
  REQUIRE(w.chunks.size() == rep.chunks);
  CHECK(rep.chunks >= 3);

  const auto origin_d = w.scene["origin"].as<std::vector<double>>();
  REQUIRE(origin_d.size() == 3);
  const Eigen::Vector3f origin = Eigen::Vector3d(origin_d[0], origin_d[1], origin_d[2]).cast<float>();
  CHECK(origin_d[0] == std::round(origin_d[0]));
  CHECK(std::abs(origin_d[0] - 1038) < 40);  // the middle of the scene, so that float32 offsets stay small

  std::map<std::uint64_t, std::size_t> by_id;
  for (std::size_t s = 0; s < syn.scene.segments.size(); ++s) by_id[syn.scene.segments[s].id] = s;
  std::size_t points = 0, rec = 0, tris = 0, segments = 0, last_appear = 0;
  for (const YAML::Node& c : w.chunks) {
    const YAML::Node seg = c["segments"];
    const auto ids = seg["id"].as<std::vector<std::uint64_t>>();
    const auto n_pts = sizes(seg["points"]), n_rec = sizes(seg["reconstruction"]);
    const auto n_tri = sizes(seg["triangles"]), n_vtx = sizes(seg["vertices"]);
    const auto appear = sizes(seg["appear"]);
    const auto centroid = seg["centroid"].as<std::vector<double>>();
    const auto pos = decoded<float>(c["positions"]), rpos = decoded<float>(c["reconstruction"]);
    const auto mpos = decoded<float>(c["mesh_positions"]);
    const auto midx = decoded<std::uint32_t>(c["mesh_indices"]);
    std::size_t p = 0, r = 0, v = 0, t = 0;
    for (std::size_t k = 0; k < ids.size(); ++k) {
      INFO("segment " << ids[k]);
      REQUIRE(by_id.count(ids[k]));
      const ViewerSegment& s = syn.scene.segments[by_id[ids[k]]];
      CHECK(appear[k] == s.appear_scan);
      CHECK(appear[k] >= last_appear);  // the timeline's order: a prefix is what has appeared
      last_appear = appear[k];
      CHECK(seg["class"][k].as<int>() == s.semantic_class);
      CHECK(seg["size"][k].as<std::size_t>() == s.size);
      CHECK(seg["frame"][k].as<std::uint64_t>() == s.frame);
      CHECK(seg["observed"][k].as<std::vector<std::uint64_t>>() == s.observed_frames);
      for (int d = 0; d < 3; ++d) CHECK(std::abs(centroid[3 * k + d] + origin_d[d] - s.centroid[d]) < 1e-3);
      // Under the budget: every point, in order, exactly (as float32 offsets from the origin).
      REQUIRE(n_pts[k] == s.points->size());
      for (std::size_t i = 0; i < n_pts[k]; ++i, ++p) {
        const Eigen::Vector3f q = (*s.points)[i] - origin;
        CHECK((pos[3 * p] == q.x() && pos[3 * p + 1] == q.y() && pos[3 * p + 2] == q.z()));
      }
      REQUIRE(n_rec[k] == s.reconstruction.size());
      for (std::size_t i = 0; i < n_rec[k]; ++i, ++r) {
        const Eigen::Vector3f q = s.reconstruction[i] - origin;
        CHECK((rpos[3 * r] == q.x() && rpos[3 * r + 1] == q.y() && rpos[3 * r + 2] == q.z()));
      }
      REQUIRE(n_tri[k] == s.mesh.triangles.size());
      REQUIRE(n_vtx[k] == s.mesh.vertices.size());
      for (std::size_t i = 0; i < n_tri[k]; ++i, ++t)
        for (int j = 0; j < 3; ++j) CHECK(midx[3 * t + std::size_t(j)] == v + s.mesh.triangles[i][std::size_t(j)]);
      for (std::size_t i = 0; i < n_vtx[k]; ++i, ++v) {
        const Eigen::Vector3f q = s.mesh.vertices[i] - origin;
        CHECK((mpos[3 * v] == q.x() && mpos[3 * v + 1] == q.y() && mpos[3 * v + 2] == q.z()));
      }
    }
    CHECK(pos.size() == 3 * p);
    CHECK(rpos.size() == 3 * r);
    CHECK(mpos.size() == 3 * v);
    CHECK(midx.size() == 3 * t);
    points += p, rec += r, tris += t, segments += ids.size();
  }
  CHECK(segments == syn.scene.segments.size());
  std::size_t all_points = 0, all_rec = 0, all_tris = 0;
  for (const auto& s : syn.scene.segments)
    all_points += s.points->size(), all_rec += s.reconstruction.size(), all_tris += s.mesh.triangles.size();
  CHECK(points == all_points);
  CHECK(rec == all_rec);
  CHECK(tris == all_tris);
  CHECK(rep.points == points);
  CHECK(rep.points_total == points);
  CHECK(rep.reconstruction_points == rec);
  CHECK(rep.mesh_triangles == tris);
  const YAML::Node counts = w.scene["counts"];
  CHECK(counts["points"].as<std::size_t>() == points);
  CHECK(counts["reconstruction_points"].as<std::size_t>() == rec);
  CHECK(counts["mesh_triangles"].as<std::size_t>() == tris);
  CHECK(counts["segments"].as<std::size_t>() == syn.scene.segments.size());
  CHECK(w.scene["title"].as<std::string>() == syn.scene.title);

  // Trajectories: one position per scan; closures sorted by scan, lines from query to anchor.
  CHECK(w.scene["scans"].as<std::size_t>() == 20);
  for (const char* key : {"ground_truth", "odometry", "corrected"}) {
    INFO(key);
    const auto t = decoded<float>(w.scene["trajectories"][key]);
    const PoseList& poses = std::string(key) == "ground_truth" ? syn.scene.ground_truth
                            : std::string(key) == "odometry"   ? syn.scene.odometry
                                                                : syn.scene.corrected;
    REQUIRE(t.size() == 3 * poses.size());
    for (std::size_t i = 0; i < poses.size(); ++i)
      for (int d = 0; d < 3; ++d) CHECK(std::abs(t[3 * i + std::size_t(d)] + origin_d[d] - poses[i].translation()[d]) < 1e-3);
  }
  const YAML::Node cl = w.scene["closures"];
  CHECK(sizes(cl["scan"]) == std::vector<std::size_t>{7, 11, 15});
  CHECK(sizes(cl["inliers"]) == std::vector<std::size_t>{9, 8, 7});
  CHECK(cl["error_m"][1].IsNull());
  CHECK(cl["error_m"][0].as<double>() == Approx(0.75));
  const auto lines = decoded<float>(cl["lines"]);
  REQUIRE(lines.size() == 18);
  CHECK(std::abs(lines[0] + origin_d[0] - syn.scene.corrected[7].translation().x()) < 1e-3);
  CHECK(std::abs(lines[3] + origin_d[0] - syn.scene.corrected[2].translation().x()) < 1e-3);
  CHECK(rep.closures == 3);
}

TEST_CASE("write_viewer: the level of detail keeps each layer within max_points, the same for the same seed",
          "[viewer]") {
  test::TempDir tmp("segmap-viewer-lod");
  const Synthetic syn(12, 9);
  std::size_t total = 0;
  for (const auto& p : syn.points) total += p.size();
  ViewerConfig cfg;
  cfg.max_points = static_cast<int>(total / 4);
  cfg.max_mesh_triangles = 8;  // two of the four tetrahedra
  cfg.chunk_points = 1000;
  const ViewerReport rep = write_viewer(syn.scene, cfg, tmp / "a", dummy_template(tmp));
  CHECK(rep.points <= std::size_t(cfg.max_points));
  CHECK(rep.points > std::size_t(cfg.max_points) - syn.points.size());  // floor loses < 1 a segment
  CHECK(rep.points_total == total);
  CHECK(rep.mesh_triangles == 8);
  CHECK(rep.mesh_triangles_total == 16);
  const Written w = read_back(tmp / "a");
  const auto o = w.scene["origin"].as<std::vector<double>>();
  const Eigen::Vector3f origin = Eigen::Vector3d(o[0], o[1], o[2]).cast<float>();
  std::map<std::uint64_t, std::size_t> by_id;
  for (std::size_t s = 0; s < syn.scene.segments.size(); ++s) by_id[syn.scene.segments[s].id] = s;
  std::size_t drawn = 0;
  for (const YAML::Node& c : w.chunks) {
    const auto ids = c["segments"]["id"].as<std::vector<std::uint64_t>>();
    const auto n_pts = sizes(c["segments"]["points"]);
    const auto pos = decoded<float>(c["positions"]);
    std::size_t p = 0;
    for (std::size_t k = 0; k < ids.size(); ++k) {
      const auto& pts = syn.points[by_id[ids[k]]];
      CHECK(n_pts[k] == pts.size() * std::size_t(cfg.max_points) / total);
      // A subset of the segment's points, each once, in their order.
      std::size_t next = 0;
      for (std::size_t i = 0; i < n_pts[k]; ++i, ++p) {
        while (next < pts.size() && !((pts[next] - origin).x() == pos[3 * p] && (pts[next] - origin).y() == pos[3 * p + 1] &&
                                      (pts[next] - origin).z() == pos[3 * p + 2]))
          ++next;
        CHECK(next < pts.size());
        ++next;
      }
    }
    drawn += p;
  }
  CHECK(drawn == rep.points);
  // The same seed, the same files; another seed, other points.
  write_viewer(syn.scene, cfg, tmp / "b", dummy_template(tmp));
  for (const auto& e : fs::directory_iterator(tmp / "a/data"))
    CHECK(io::read_file(e.path()) == io::read_file(tmp / "b/data" / e.path().filename()));
  ViewerConfig other = cfg;
  other.seed = 2;
  write_viewer(syn.scene, other, tmp / "c", dummy_template(tmp));
  CHECK(io::read_file(tmp / "a/data/0000.js") != io::read_file(tmp / "c/data/0000.js"));
}

TEST_CASE("write_viewer: a rerun replaces the files and drops parts of a larger earlier run", "[viewer]") {
  test::TempDir tmp("segmap-viewer-rerun");
  const Synthetic syn;
  ViewerConfig cfg;
  cfg.chunk_points = 1000;
  const ViewerReport many = write_viewer(syn.scene, cfg, tmp / "viewer", dummy_template(tmp));
  REQUIRE(many.chunks > 1);
  test::write_text(tmp / "viewer/data/notes.txt", "mine\n");
  cfg.chunk_points = 100000;
  const ViewerReport one = write_viewer(syn.scene, cfg, tmp / "viewer", dummy_template(tmp));
  CHECK(one.chunks == 1);
  CHECK(fs::exists(tmp / "viewer/data/0000.js"));
  CHECK(!fs::exists(tmp / "viewer/data/0001.js"));
  CHECK(fs::exists(tmp / "viewer/data/notes.txt"));  // not ours: kept
  for (const auto& e : fs::directory_iterator(tmp / "viewer/data"))
    CHECK(e.path().filename().string().find(".tmp-") == std::string::npos);
  CHECK(read_back(tmp / "viewer").chunks.size() == 1);
}

TEST_CASE("write_viewer: a missing page template is an error naming it", "[viewer]") {
  test::TempDir tmp("segmap-viewer-bad");
  const Synthetic syn(2);
  try {
    write_viewer(syn.scene, ViewerConfig{}, tmp / "viewer", tmp / "nowhere/index.html");
    FAIL("no error");
  } catch (const InputError& e) {
    CHECK(std::string(e.what()).find("nowhere/index.html") != std::string::npos);
  }
}

TEST_CASE("segmap-localize: --no-viewer writes no viewer, and without the page template it warns and finishes",
          "[viewer][app][e2e]") {
  test::TempDir tmp("segmap-viewer-app");
  const test::SyntheticTown town(8, 0.2);
  const PoseList gt = test::write_town_drive(town, tmp / "kitti", 0.5, 6.0, true);
  const std::string args = " --kitti " + (tmp / "kitti").string() +
                           " --sequence 00 --no-plots --mode online --set segmentation.ground_removal.enabled=false"
                           " --set segmentation.local_map.radius_m=40 --set segmentation.local_map.voxel_size_m=0.2"
                           " --set segmentation.euclidean.growing_radius_m=0.35"
                           " --set segmentation.tracks.min_segment_points=40 --out ";
  const auto off = test::run_command(test::app_path("segmap-localize") + args + (tmp / "off").string() + " --no-viewer");
  INFO(off.output);
  REQUIRE(off.exit_code == 0);
  CHECK(!fs::exists(tmp / "off/viewer"));
  CHECK(io::read_file(tmp / "off/summary.yaml").find("\nviewer:") == std::string::npos);
  // A copy of the program in a bin/ without ../share/segmap/viewer/index.html beside it (the build-tree RPATH
  // still finds the libraries): a build without libjs-three.
  fs::create_directories(tmp / "prefix/bin");
  fs::copy_file(test::app_path("segmap-localize"), tmp / "prefix/bin/segmap-localize");
  const auto bare = test::run_command((tmp / "prefix/bin/segmap-localize").string() + args + (tmp / "bare").string());
  INFO(bare.output);
  REQUIRE(bare.exit_code == 0);
  CHECK(bare.output.find("warning: viewer: the page template") != std::string::npos);
  CHECK(bare.output.find("apt-get install libjs-three") != std::string::npos);
  CHECK(!fs::exists(tmp / "bare/viewer"));
  CHECK(io::read_file(tmp / "bare/summary.yaml").find("\nviewer: {written: false,") != std::string::npos);
  CHECK(fs::exists(tmp / "bare/poses_optimized.txt"));
}
