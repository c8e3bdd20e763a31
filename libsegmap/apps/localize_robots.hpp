#pragma once
// segmap-localize --robots N: multi-robot localization against one central map (map-query:
// ground-truth poses, associations and bandwidth) or, with --mode online, the multi-robot
// online system (MultiRobotSystem: drifting odometry, one joint pose graph).

#include <filesystem>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "segmap/io/kitti.hpp"
#include "segmap/localization/localizer.hpp"
#include "segmap/localization/map_file.hpp"
#include "segmap/localization/multi_robot_system.hpp"
#include "segmap/localization/segmap_system.hpp"
#include "localize_odometry.hpp"
#include "localize_timing.hpp"

namespace segmap::app {

/// Runs the robots over `frames` (split into `robots` contiguous drives), appends the rows of
/// localizations.csv to `csv` and the scans' timings to `timings`, saves the map to `map_out`
/// (if not empty) and returns the summary.yaml lines.
std::string run_robots(int robots, const io::KittiSequence& gt_seq, const std::vector<std::size_t>& frames,
                       const localization::LocalizerConfig& localizer,
                       const segmentation::SegmentationPipelineConfig& segmentation,
                       const recognition::SegmentMapConfig& map_config, description::SegmentDescriber& describer,
                       const std::string& map_out, std::ostringstream& csv, std::vector<Timing>& timings);

/// --mode online: the robots drive `frames` (split into `robots` contiguous drives) with the
/// odometry of `drive`, each rebased to start at the identity (robot 0 keeps its own: its frame is
/// the reference), through one MultiRobotSystem. Appends the closures to `csv` and the scans'
/// timings to `timings`, writes poses_optimized_robot<r>.txt and poses_odometry_robot<r>.txt
/// (cam0, robot 0's frame / own frames) into `outdir` and returns the summary.yaml lines (with
/// `gt_seq`'s poses, when it has them, the per-robot and joint errors; constraints more than
/// `wrong_beyond_m` off the truth count as wrong). With `map_out`, saves the joint map (the segments of
/// the robots linked to robot 0, corrected into robot 0's frame: MultiRobotSystem::joint_map), with
/// their points when `map_points`. With `prior` (--map FILE): the drives localize against that
/// saved map too (MultiRobotSystem's robot 0, the map's frame; constraints of kind "prior"), their
/// errors are against the truth in the map's frame, and the saved map is the prior plus the drives'
/// new segments, with the prior's scan poses followed by the drives'.
std::string run_robots_online(int robots, const io::KittiSequence& gt_seq, const OdometryChoice& odometry_choice,
                              const std::vector<std::size_t>& frames, const localization::SegMapSystemConfig& system,
                              const localization::InterRobotConfig& inter, double wrong_beyond_m,
                              description::SegmentDescriber& describer, const std::filesystem::path& outdir,
                              std::ostringstream& csv, std::vector<Timing>& timings, const std::string& map_out = "",
                              bool map_points = false, std::optional<localization::MapFile> prior = std::nullopt);

}  // namespace segmap::app
