#pragma once
// segmap-localize --robots N: multi-robot localization against one central map (map-query:
// localization::CentralMapQuery, ground-truth poses, associations and bandwidth) or, with --mode
// online, the multi-robot online system (MultiRobotSystem: drifting odometry, one joint pose
// graph). Both split the drive with localization::split_drive; here are their outputs.

#include <filesystem>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "segmap/io/kitti.hpp"
#include "segmap/localization/central_map_query.hpp"
#include "segmap/localization/map_file.hpp"
#include "segmap/localization/multi_robot_system.hpp"
#include "segmap/localization/segmap_system.hpp"
#include "localize_odometry.hpp"
#include "localize_timing.hpp"

namespace segmap::app {

/// Runs localization::CentralMapQuery with `config` over `frames` (split into config.robots
/// contiguous drives, placed with `gt_seq`'s poses), appends the rows of localizations.csv to `csv`
/// and the scans' timings to `timings`, saves the map to `map_out` (if not empty) and returns the
/// summary.yaml lines.
std::string run_robots(const io::KittiSequence& gt_seq, const std::vector<std::size_t>& frames,
                       const localization::CentralMapQueryConfig& config, description::SegmentDescriber& describer,
                       const std::string& map_out, std::ostringstream& csv, std::vector<Timing>& timings);

/// --mode online with several robots or a prior map.
struct RobotsOnlineRunOptions {
  int robots = 1;
  localization::InterRobotConfig inter;  ///< inter-robot constraints (multi_robot)
  double correct_within_m = 3.0;  ///< constraints further off the truth count as wrong (evaluation.correct_within_m)
  std::string map_out;            ///< --save-map (empty: none)
  bool map_points = false;        ///< --map-points
  /// --map: the saved map the drives localize against too (MultiRobotSystem's prior).
  std::optional<localization::MapFile> prior;
};

/// --mode online: the robots drive `frames` (split into opt.robots contiguous drives) with the
/// odometry of `odometry_choice`, each rebased to start at the identity (robot 0 keeps its own: its
/// frame is the reference), through one MultiRobotSystem. Appends the closures to `csv` and the
/// scans' timings to `timings`, writes poses_optimized_robot<r>.txt and poses_odometry_robot<r>.txt
/// (cam0, robot 0's frame / own frames) into `outdir` and returns the summary.yaml lines (with
/// `gt_seq`'s poses, when it has them, the per-robot and joint errors). With opt.map_out, saves the
/// joint map (the segments of the robots linked to robot 0, corrected into robot 0's frame:
/// MultiRobotSystem::joint_map), with their points when opt.map_points. With opt.prior: the drives
/// localize against that saved map too (MultiRobotSystem's robot 0, the map's frame; constraints of
/// kind "prior"), their errors are against the truth in the map's frame, and the saved map is the
/// prior plus the drives' new segments, with the prior's scan poses followed by the drives'. `opt`
/// is taken by value: its prior moves into the system.
std::string run_robots_online(const io::KittiSequence& gt_seq, const OdometryChoice& odometry_choice,
                              const std::vector<std::size_t>& frames, const localization::SegMapSystemConfig& system,
                              description::SegmentDescriber& describer, RobotsOnlineRunOptions opt,
                              const std::filesystem::path& outdir, std::ostringstream& csv,
                              std::vector<Timing>& timings);

}  // namespace segmap::app
