// The browser viewer in a real browser (docs/viewer.md): Debian's headless Chromium with SwiftShader's
// software WebGL opens the index.html that segmap-localize wrote, from file:// (no server), with ?selftest=1. The page
// loads every data part, draws a frame, clicks a segment through its pick code path and writes what it drew into
// <pre id="selftest">; the test compares that with what the run wrote, and checks a screenshot is not blank.
// Built only with SEGMAP_VIEWER_TESTS (a chromium binary and the page; tests/viewer/CMakeLists.txt).
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <set>

#include <catch2/catch.hpp>
#include <yaml-cpp/yaml.h>

#include "segmap/output/viewer.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/io/kitti.hpp"
#include "synthetic_drive.hpp"
#include "test_support.hpp"

using namespace segmap;
namespace fs = std::filesystem;

namespace {

std::string unescape_html(std::string s) {
  const std::pair<const char*, const char*> entities[] = {{"&lt;", "<"}, {"&gt;", ">"}, {"&quot;", "\""}, {"&#39;", "'"},
                                                          {"&amp;", "&"}};
  for (const auto& [from, to] : entities)
    for (std::size_t at = s.find(from); at != std::string::npos; at = s.find(from, at + 1)) s.replace(at, std::strlen(from), to);
  return s;
}

std::string chromium(const fs::path& profile, const std::string& what) {
  // --enable-unsafe-swiftshader: WebGL on the CPU (Chromium 150 and later no longer fall back to it silently).
  return std::string(SEGMAP_CHROMIUM) + " --headless --no-sandbox --disable-gpu --enable-unsafe-swiftshader" +
         " --no-first-run --disable-extensions --user-data-dir=" + profile.string() +
         " --window-size=1000,700 --virtual-time-budget=60000 " + what;
}

// The page's selftest JSON after it has loaded everything (--dump-dom), parsed.
YAML::Node selftest(const fs::path& page, const std::string& query, const fs::path& profile) {
  const std::string url = "'file://" + fs::absolute(page).string() + "?selftest=1" + query + "'";
  const auto r = test::run_command(chromium(profile, "--dump-dom " + url) + " 2>/dev/null");
  INFO(r.output.substr(0, 2000));
  REQUIRE(r.exit_code == 0);
  const std::string open = "<pre id=\"selftest\">";
  const auto a = r.output.find(open);
  REQUIRE(a != std::string::npos);
  const auto b = r.output.find("</pre>", a);
  REQUIRE(b != std::string::npos);
  const std::string json = unescape_html(r.output.substr(a + open.size(), b - a - open.size()));
  INFO("selftest: " << json);
  REQUIRE(!json.empty());
  const YAML::Node n = YAML::Load(json);
  REQUIRE(!n["error"]);
  return n;
}

// A screenshot of the page, and how many distinct colours it has and which share of it is not the background.
std::pair<long, double> screenshot(const fs::path& page, const std::string& query, const fs::path& profile,
                                   const fs::path& png) {
  const std::string url = "'file://" + fs::absolute(page).string() + "?selftest=1" + query + "'";
  const auto r = test::run_command(chromium(profile, "--screenshot=" + png.string() + " " + url) + " 2>/dev/null");
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  REQUIRE(fs::exists(png));
  // Debian's python3-matplotlib reads PNG; the background is the page's clear colour (#101418).
  const auto m = test::run_command(
      "/usr/bin/python3 -c \"import sys, numpy as np, matplotlib.image as mi; a = mi.imread(sys.argv[1])[:, :, :3]; "
      "q = np.round(a * 255).astype(int); c = q[:, :, 0] * 65536 + q[:, :, 1] * 256 + q[:, :, 2]; "
      "print(len(np.unique(c)), float(np.mean(c != 0x101418)))\" " + png.string());
  INFO(m.output);
  REQUIRE(m.exit_code == 0);
  long colours = 0;
  double share = 0;
  REQUIRE(std::sscanf(m.output.c_str(), "%ld %lf", &colours, &share) == 2);
  return {colours, share};
}

std::size_t count_in(const YAML::Node& n, const char* key) { return n[key].as<std::size_t>(); }

}  // namespace

TEST_CASE("the viewer of a segmap-localize online run draws what the run wrote, from file://", "[viewer][browser][e2e]") {
  test::TempDir tmp("segmap-viewer-browser");
  const test::SyntheticTown town(8, 0.2);
  const PoseList gt = test::write_town_drive(town, tmp / "kitti", 1.3, 4.5, true);
  const auto r = test::run_command(
      test::app_path("segmap-localize") + " --kitti " + (tmp / "kitti").string() +
      " --sequence 00 --no-plots --mode online --set segmentation.ground_removal.enabled=false"
      " --set segmentation.local_map.radius_m=40 --set segmentation.local_map.voxel_size_m=0.2"
      " --set segmentation.euclidean.growing_radius_m=0.35 --set segmentation.tracks.min_segment_points=40"
      " --set localizer.time_filter_s=20 --set map.duplicate_time_window_s=20 --out " + (tmp / "loc").string());
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  const YAML::Node sum = YAML::LoadFile((tmp / "loc/summary.yaml").string());
  REQUIRE(sum["viewer"]);
  const YAML::Node v = sum["viewer"];
  const std::size_t closures = sum["loop_closures"].as<std::size_t>();
  REQUIRE(closures > 0);
  CHECK(count_in(v, "closures") == closures);
  CHECK(count_in(v, "points") == sum["map_export"]["points"].as<std::size_t>());  // under the budget: all
  CHECK(count_in(v, "segments") == sum["map_export"]["segments"].as<std::size_t>());
  REQUIRE(fs::exists(tmp / "loc/viewer/index.html"));

  const YAML::Node st = selftest(tmp / "loc/viewer/index.html", "", tmp / "profile");
  CHECK(count_in(st, "chunks") == count_in(v, "chunks"));
  const YAML::Node drawn = st["drawn"];
  CHECK(count_in(drawn, "map_points") == count_in(v, "points"));
  CHECK(count_in(drawn, "closure_lines") == closures);
  CHECK(count_in(drawn, "trajectory_points") == 3 * gt.size());  // ground truth, odometry, corrected
  // What WebGL was asked to draw in that frame: the map's points (the other point layer is off by default), the
  // closures' lines and the trajectories' segments.
  const YAML::Node gl = st["renderer"];
  CHECK(count_in(gl, "points") == count_in(v, "points"));
  CHECK(count_in(gl, "lines") == closures + 3 * (gt.size() - 1));
  // The click on the largest segment's centroid picked it.
  REQUIRE(st["pick"]);
  CHECK(st["pick"]["picked"].as<std::uint64_t>() == st["pick"]["target"].as<std::uint64_t>());
  CHECK(st["pick"]["info"].as<std::string>().find("segment " + st["pick"]["target"].as<std::string>()) == 0);
  CHECK(st["pick"]["info"].as<std::string>().find("observations: ") != std::string::npos);

  // The whole map, as the page opens (no click, which moves the camera to the segment).
  const auto [colours, share] = screenshot(tmp / "loc/viewer/index.html", "&pick=none", tmp / "profile", tmp / "shot.png");
  CHECK(colours > 50);
  CHECK(share > 0.05);
  if (const char* keep = std::getenv("SEGMAP_VIEWER_TEST_KEEP")) fs::copy(tmp.path(), keep, fs::copy_options::recursive);
}

TEST_CASE("the viewer draws the reconstruction and mesh layers, and picks a given segment", "[viewer][browser][e2e]") {
  test::TempDir tmp("segmap-viewer-browser-layers");
  // Four separated blobs of points, each with a decoded cloud beside it and a tetrahedron for a mesh.
  std::vector<std::vector<Eigen::Vector3f>> pts(4);
  output::ViewerScene scene;
  for (std::size_t i = 0; i < 10; ++i) {
    Pose p = Pose::Identity();
    p.translation() = Eigen::Vector3d(500.0 + 4.0 * double(i), 200.0, 0.0);
    scene.corrected.push_back(p);
    scene.frames.push_back(i);
  }
  for (std::size_t s = 0; s < pts.size(); ++s) {
    const Eigen::Vector3f c(500.f + 12.f * float(s), 210.f, 1.f);
    for (int a = 0; a < 20; ++a)
      for (int b = 0; b < 20; ++b)
        for (int k = 0; k < 3; ++k) pts[s].push_back(c + Eigen::Vector3f(0.1f * float(a), 0.1f * float(b), 0.5f * float(k)));
    output::ViewerSegment v;
    v.id = 7000 + s;
    v.semantic_class = int(s) % 3;
    v.points = &pts[s];
    v.size = pts[s].size();
    v.centroid = (c + Eigen::Vector3f(0.95f, 0.95f, 0.5f)).cast<double>();
    v.observed_frames = {s, s + 1};
    v.frame = s + 1;
    v.appear_scan = 2 * s;
    for (std::size_t i = 0; i < pts[s].size(); i += 3) v.reconstruction.push_back(pts[s][i] + Eigen::Vector3f(0, 0, 3));
    const Eigen::Vector3f m = c + Eigen::Vector3f(0, 0, 5);
    v.mesh.vertices = {m, m + Eigen::Vector3f(2, 0, 0), m + Eigen::Vector3f(0, 2, 0), m + Eigen::Vector3f(0, 0, 2)};
    v.mesh.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
    scene.segments.push_back(std::move(v));
  }
  output::ViewerConfig cfg;
  cfg.chunk_points = 1000;
  const output::ViewerReport rep = output::write_viewer(scene, cfg, tmp / "viewer", SEGMAP_VIEWER_PAGE);
  REQUIRE(rep.chunks >= 2);
  const YAML::Node st =
      selftest(tmp / "viewer/index.html", "&layers=map,reconstruction,mesh,closures&pick=7002&colour=height", tmp / "profile");
  CHECK(count_in(st["drawn"], "map_points") == rep.points);
  CHECK(count_in(st["drawn"], "reconstruction_points") == rep.reconstruction_points);
  CHECK(count_in(st["drawn"], "mesh_triangles") == 16);
  CHECK(count_in(st["drawn"], "closure_lines") == 0);
  CHECK(count_in(st["renderer"], "points") == rep.points + rep.reconstruction_points);
  CHECK(count_in(st["renderer"], "triangles") == 16);
  CHECK(st["drawn"]["trajectories"].as<std::vector<std::string>>() == std::vector<std::string>{"corrected"});
  CHECK(st["pick"]["target"].as<std::uint64_t>() == 7002);
  CHECK(st["pick"]["picked"].as<std::uint64_t>() == 7002);
  CHECK(st["pick"]["info"].as<std::string>().find("class: building") != std::string::npos);
  CHECK(st["pick"]["info"].as<std::string>().find("observations: 2, in frames 2, 3") != std::string::npos);
}
