#pragma once
// Trajectory files of other tools: KITTI's poses format (12 numbers a line: a 3x4 row-major pose)
// and TUM's (timestamp tx ty tz qx qy qz qw a line, '#' comments), as written by evo, KISS-ICP,
// most SLAM systems' exporters.

#include <filesystem>
#include <string>
#include <vector>

#include "segmap/common/types.hpp"

namespace segmap::io {

struct TrajectoryFile {
  PoseList poses;
  std::vector<double> times;  ///< TUM's timestamps (seconds); empty for KITTI's format
  std::string format;         ///< "kitti" or "tum"
};

/// Reads a trajectory. `format`: kitti, tum, or auto (the first data line's count of numbers: 12 is
/// KITTI, 8 is TUM). Throws InputError naming the file and line: not a number, a wrong count, a
/// non-finite value, a pose that is not rigid, a quaternion whose norm is not 1 within 1e-3 (it is
/// normalised when within), TUM times that do not increase, no poses at all.
TrajectoryFile read_trajectory(const std::filesystem::path& path, const std::string& format = "auto");

}  // namespace segmap::io
