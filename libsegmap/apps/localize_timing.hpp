#pragma once
// segmap-localize's per-scan timings: timings.csv and the summary.yaml lines, and the order
// statistics its summaries use.

#include <cstddef>
#include <string>
#include <vector>

#include "segmap/common/statistics.hpp"
#include "segmap/localization/localizer.hpp"

namespace segmap::app {

struct Timing {
  std::size_t frame = 0;
  localization::ScanTimings t;
  double map_update_ms = 0, pose_graph_ms = 0, baseline_ms = 0, io_ms = 0, baseline_icp_ms = 0;
  double odometry_ms = 0;  ///< the LiDAR odometry front end (online with --odometry lidar)
  double total_ms() const { return t.total_ms() + map_update_ms + pose_graph_ms + odometry_ms; }
};

/// timings.csv: one row per scan.
std::string timings_csv(const std::vector<Timing>& rows);
/// Mean per stage and the rate of the pipeline (without reading scans from disk), as summary.yaml lines.
std::string timing_summary(const std::vector<Timing>& rows);

}  // namespace segmap::app
