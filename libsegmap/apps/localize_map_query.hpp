#pragma once
// segmap-localize --mode map-query (one drive): the map (built from the first map_scans scans, or a
// saved map, or one segmented from a prior dense cloud), the queries against it with the optional Scan
// Context baseline, the revisit classification, the precision-recall curve and the summary.yaml lines.
// Multi-robot map-query runs are localize_robots.hpp.

#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "segmap/description/segment_describer.hpp"
#include "segmap/io/kitti.hpp"
#include "segmap/localization/map_cloud.hpp"
#include "segmap/localization/query_evaluation.hpp"
#include "segmap/localization/scan_context.hpp"
#include "segmap/localization/segmap_system.hpp"
#include "localize_timing.hpp"

namespace segmap::app {

/// What the map-query run takes from segmap-localize's config and flags besides the system's config.
struct MapQueryRunOptions {
  localization::ScanContextConfig scan_context;      ///< the baseline (scan_context)
  localization::QueryEvaluationConfig evaluation;    ///< revisits, recall, precision, pr_curve.csv (evaluation)
  localization::MapCloudConfig map_cloud_config;     ///< segmenting --map-cloud (map_cloud)
  std::string map_cloud;   ///< --map-cloud: a prior dense cloud to segment into the map (empty: none)
  std::string map_in;      ///< --map: a saved map to localize against (empty: none)
  std::string baseline;    ///< --baseline: empty or "scancontext"
  std::string map_out;     ///< --save-map (empty: none)
  bool map_points = false; ///< --map-points
  std::string producer;    ///< the map file's free text
  /// --placement: the drive's ground-truth frame in the map's frame (a map merged from several towns).
  Pose placement = Pose::Identity();
  std::string scan_context_out;                 ///< --save-scan-context: the map scans' Scan Context database
  std::vector<std::string> scan_context_in;     ///< --scan-context FILE[@x,y,z,yaw_deg]: databases of a saved map's scans
};

/// Builds the map from the first map_scans of `frames` (ground truth from `gt_seq`), or takes the
/// prior of `opt` (every scan a query), localizes the remaining scans (odometry of `drive`), appends
/// their rows to `csv` (localizations.csv) and their timings to `timings`, writes pr_curve.csv into
/// `outdir`, saves the map to opt.map_out (if not empty) and returns the summary.yaml lines.
std::string run_map_query(const io::KittiSequence& gt_seq, const io::KittiSequence& drive,
                          const std::vector<std::size_t>& frames,
                          const localization::SegMapSystemConfig& system_config,
                          description::SegmentDescriber& describer, const MapQueryRunOptions& opt,
                          const std::filesystem::path& outdir, std::ostringstream& csv,
                          std::vector<Timing>& timings);

}  // namespace segmap::app
