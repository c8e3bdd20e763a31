#pragma once
// segmap-localize's viewer of an online run (docs/viewer.md): the run's scene written through output/viewer.hpp.

#include <filesystem>
#include <string>
#include <vector>

#include "segmap/localization/segmap_system.hpp"
#include "segmap/output/viewer.hpp"

namespace segmap::app {

/// The online run's viewer, after system.finish(): `scene` holds the closures (scan, frames, error) and the exported
/// segments (none without the map export: then every live map segment, without points); this adds the trajectories
/// (corrected, odometry and `ground_truth`, one pose per scan of `used`, or empty), puts each closure's line from the
/// query's to the anchor's corrected position, and writes `outdir`/viewer. Returns summary.yaml's `viewer:` line;
/// without the page template a warning and `viewer: {written: false, ...}`.
std::string write_online_viewer(output::ViewerScene scene, const localization::SegMapSystem& system,
                                const std::vector<std::size_t>& used, const PoseList& ground_truth,
                                const output::ViewerConfig& config, double correct_within_m, bool exported,
                                const std::string& title, const std::filesystem::path& outdir);

}  // namespace segmap::app
