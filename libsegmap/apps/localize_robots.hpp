#pragma once
// segmap-localize --robots N (multi-robot localization against one central map).

#include <sstream>
#include <string>
#include <vector>

#include "segmap/io/kitti.hpp"
#include "segmap/localization/localizer.hpp"
#include "localize_timing.hpp"

namespace segmap::app {

/// Runs the robots over `frames` (split into `robots` contiguous drives), appends the rows of
/// localizations.csv to `csv` and the scans' timings to `timings`, saves the map to `map_out`
/// (if not empty) and returns the summary.yaml lines.
std::string run_robots(int robots, const io::KittiSequence& gt_seq, const std::vector<std::size_t>& frames,
                       const localization::LocalizerConfig& localizer,
                       const segmentation::SegmentationPipelineConfig& segmentation,
                       const recognition::SegmentMapConfig& map_config, localization::SegmentDescriber& describer,
                       const std::string& map_out, std::ostringstream& csv, std::vector<Timing>& timings);

}  // namespace segmap::app
