// segmap-localize's viewer of an online run: trajectories, closures and the map segments into the scene
// (output/viewer.hpp), written next to the run's other outputs.
#include "localize_viewer.hpp"

#include <algorithm>

#include "segmap/app/cli.hpp"
#include "segmap/app/viewer_page.hpp"

namespace segmap::app {

namespace fs = std::filesystem;


std::string write_online_viewer(output::ViewerScene scene, const localization::SegMapSystem& system,
                                const std::vector<std::size_t>& used, const PoseList& ground_truth,
                                const output::ViewerConfig& config, double correct_within_m, bool exported,
                                const std::string& title, const fs::path& outdir) {
  const fs::path page = viewer_template_path();
  if (page.empty()) {
    app::warn("viewer: the page template (share/segmap/viewer/index.html beside bin/) is missing: this build found no "
              "three.js (apt-get install libjs-three, or scripts/install-deps.sh, then re-run cmake); viewer/ not written");
    return "viewer: {written: false, reason: no page template (libjs-three missing at build time)}\n";
  }
  scene.title = title;
  scene.frames.assign(used.begin(), used.end());
  scene.corrected = system.poses();
  scene.odometry = system.odometry();
  scene.ground_truth = ground_truth;
  scene.correct_within_m = correct_within_m;
  if (!exported) {
    const recognition::SegmentMap& map = system.map();
    for (std::uint32_t s = 0; s < map.slots(); ++s)
      if (map.alive(s)) scene.segments.push_back(output::viewer_segment(map, s, scene.frames));
  }
  for (output::ViewerClosure& k : scene.closures) {
    const auto node = [&](std::uint64_t frame) {
      const auto it = std::lower_bound(scene.frames.begin(), scene.frames.end(), frame);
      return std::min<std::size_t>(static_cast<std::size_t>(it - scene.frames.begin()), scene.corrected.size() - 1);
    };
    k.from = scene.corrected[node(k.query_frame)].translation();
    k.to = scene.corrected[node(k.anchor_frame)].translation();
  }
  const output::ViewerReport rep = output::write_viewer(scene, config, outdir / "viewer", page);
  return rep.yaml();
}

}  // namespace segmap::app
