#pragma once
// segmap-localize --mode online (one drive): the loop over the scans through a SegMapSystem, and the
// summary.yaml lines of the run (closures, revisits, drift, trajectory errors, the saved and exported
// map). Multi-robot online runs are localize_robots.hpp.

#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "segmap/description/segment_describer.hpp"
#include "segmap/io/kitti.hpp"
#include "segmap/localization/segmap_system.hpp"
#include "localize_odometry.hpp"
#include "localize_timing.hpp"
#include "localize_viewer.hpp"

namespace segmap::app {

/// What the online run takes from segmap-localize's config and flags besides the system's config.
struct OnlineRunOptions {
  double correct_within_m = 3.0;   ///< closures further off the truth count as wrong (evaluation.correct_within_m)
  double revisit_radius_m = 5.0;   ///< revisit scans (evaluation.revisit_radius_m)
  bool export_map = true;          ///< map.ply, the reconstruction and the mesh (keeps the map's points)
  double reconstruction_threshold = 0.0;
  std::size_t mesh_max_triangles = 3000000;
  std::string map_out;             ///< --save-map (empty: none)
  bool map_points = false;         ///< --map-points
  std::string producer;            ///< the map file's free text
  output::ViewerConfig viewer;             ///< viewer/index.html (viewer.*)
};

/// Runs `frames` with the odometry of `drive_odometry` (truth and scans from `gt_seq`), appends the closures to
/// `csv` (localizations.csv) and the scans' timings to `timings`, writes poses_optimized.txt,
/// poses_odometry.txt and (with truth) poses_ground_truth.txt into `outdir`, and returns the
/// summary.yaml lines.
std::string run_online(const io::KittiSequence& gt_seq, DriveOdometry& drive_odometry,
                       const std::vector<std::size_t>& frames, localization::SegMapSystemConfig system_config,
                       description::SegmentDescriber& describer, const OnlineRunOptions& opt,
                       const std::filesystem::path& outdir, std::ostringstream& csv, std::vector<Timing>& timings);

}  // namespace segmap::app
