#include "segmap/io/trajectory_file.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

#include "segmap/io/atomic_file.hpp"
#include "segmap/common/printable.hpp"
#include "segmap/common/error.hpp"
#include "segmap/common/pose_math.hpp"
#include "segmap/io/kitti.hpp"
#include "segmap/io/text_numbers.hpp"

namespace segmap::io {

namespace fs = std::filesystem;

TrajectoryFile read_trajectory(const fs::path& path, const std::string& format) {
  if (format != "auto" && format != "kitti" && format != "tum")
    throw ConfigError("trajectory format '" + format + "' is not one of: auto kitti tum");
  std::error_code ec;
  io::require_regular_file(path);
  std::ifstream in(path);
  if (!in) throw InputError(path.string() + ": cannot open: " + std::strerror(errno));
  TrajectoryFile out;
  out.format = format;
  std::string line;
  std::size_t lineno = 0;
  std::vector<double> v;
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const auto first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;
    const std::string at = path.string() + ":" + std::to_string(lineno);
    std::string bad;
    if (!parse_numbers(line, v, bad)) throw InputError(at + ": '" + printable(bad, 40) + "' is not a number");
    if (out.format == "auto") {
      if (v.size() == 12) out.format = "kitti";
      else if (v.size() == 8) out.format = "tum";
      else
        throw InputError(at + ": " + std::to_string(v.size()) +
                         " numbers: neither KITTI's 12 (a 3x4 pose) nor TUM's 8 (t x y z qx qy qz qw)");
    }
    const std::size_t want = out.format == "kitti" ? 12 : 8;
    if (v.size() != want)
      throw InputError(at + ": expected " + std::to_string(want) + " numbers (" +
                       (out.format == "kitti" ? "a 3x4 pose" : "t x y z qx qy qz qw") + "), found " +
                       std::to_string(v.size()));
    for (double x : v)
      if (!std::isfinite(x)) throw InputError(at + ": a value is not finite");
    Pose T = Pose::Identity();
    if (out.format == "kitti") {
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 4; ++c) T.matrix()(r, c) = v[4 * r + c];
      const std::string problem = rigid_transform_problem(T.matrix().topRows<3>());
      if (!problem.empty()) throw InputError(at + ": the pose is not a rigid transform: " + problem);
    } else {
      Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
      const double norm = q.norm();
      if (std::abs(norm - 1.0) > 1e-3)
        throw InputError(at + ": the quaternion's norm is " + std::to_string(norm) + ", not 1");
      q.normalize();
      T.linear() = q.toRotationMatrix();
      T.translation() = Eigen::Vector3d(v[1], v[2], v[3]);
      const std::string problem = rigid_transform_problem(T.matrix().topRows<3>());
      if (!problem.empty()) throw InputError(at + ": the pose is not a rigid transform: " + problem);
      if (!out.times.empty() && !(v[0] > out.times.back()))
        throw InputError(at + ": time " + std::to_string(v[0]) + " s is not after the line before's (" +
                         std::to_string(out.times.back()) + " s): times must increase");
      out.times.push_back(v[0]);
    }
    out.poses.push_back(T);
  }
  if (in.bad()) throw InputError(path.string() + ": read error");
  if (out.poses.empty()) throw InputError(path.string() + ": no poses in the trajectory file");
  return out;
}

}  // namespace segmap::io
