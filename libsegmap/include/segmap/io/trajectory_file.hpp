#pragma once
// Trajectory files of other tools: KITTI's poses format (12 numbers a line: a 3x4 row-major pose)
// and TUM's (timestamp tx ty tz qx qy qz qw a line, '#' comments), as written by evo, KISS-ICP,
// most SLAM systems' exporters.

#include <filesystem>
#include <string>
#include <vector>

#include "segmap/common/input_policy.hpp"
#include "segmap/common/types.hpp"

namespace segmap::io {

/// What a trajectory file (KITTI or TUM format) must satisfy, checked by io::read_trajectory (policy::Invariant).
inline constexpr policy::Invariant kTrajectoryInvariants[] = {
    {"trajectory.number", "every token is a number", policy::Treatment::Error, "is not a number", "io::read_trajectory"},
    {"trajectory.count", "every line holds 12 numbers (KITTI) or 8 (TUM: time x y z qx qy qz qw), one format in the file", policy::Treatment::Error, "numbers", "io::read_trajectory"},
    {"trajectory.finite", "every value is finite", policy::Treatment::Error, "is not finite", "io::read_trajectory"},
    {"trajectory.rigid", "every pose is a rigid transform; a TUM quaternion has norm 1 within 1e-3", policy::Treatment::Error, "is not a rigid transform|quaternion", "io::read_trajectory"},
    {"trajectory.times", "TUM times strictly increase", policy::Treatment::Error, "is not after", "io::read_trajectory"},
    {"trajectory.nonempty", "the file holds a pose", policy::Treatment::Error, "no poses", "io::read_trajectory"},
};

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
