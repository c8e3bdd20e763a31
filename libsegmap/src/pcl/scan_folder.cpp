#include "segmap/io/scan_folder.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <fstream>

#include "segmap/common/error.hpp"
#include "segmap/io/kitti.hpp"
#include "segmap/io/point_cloud_file.hpp"
#include "segmap/io/trajectory_file.hpp"

namespace segmap::io {

namespace fs = std::filesystem;

namespace {

std::string lower_extension(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return ext;
}

class FolderReader : public ScanReader {
 public:
  FolderReader(std::vector<fs::path> files, std::vector<double> times)
      : files_(std::move(files)), times_(std::move(times)) {}
  RawScan read(std::size_t frame) const override {
    const fs::path& f = files_.at(frame);
    if (lower_extension(f) == ".bin") {
      RawScan raw;
      raw.points = read_velodyne_bin(f);
      return raw;
    }
    std::error_code ec;
    if (fs::file_size(f, ec) == 0 && !ec) return RawScan{};
    PointCloud2Options options;  // absolute per-point times are made relative to the scan's time
    if (frame < times_.size()) options.stamp_s = times_[frame];
    return read_point_cloud_scan(f, options);
  }
  std::string name(std::size_t frame) const override { return files_.at(frame).string(); }

 private:
  std::vector<fs::path> files_;
  std::vector<double> times_;
};

}  // namespace

SourceDescription open_scan_folder(const fs::path& folder, const ScanFolderConfig& config) {
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) throw InputError(folder.string() + ": no such folder");
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(folder)) {
    const std::string ext = lower_extension(entry.path());
    if (ext != ".bin" && ext != ".pcd" && ext != ".ply") continue;
    if (!entry.is_regular_file())
      throw InputError(entry.path().string() + ": has a scan's extension but is not a regular file");
    files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  if (files.empty()) throw InputError(folder.string() + ": no scan files (.bin, .pcd or .ply)");

  SourceDescription d;
  d.sequence = folder.filename().empty() ? folder.parent_path().filename().string() : folder.filename().string();
  d.location = folder;
  d.frames = files.size();
  for (std::size_t k = 0; k < files.size(); ++k) {
    const fs::path& f = files[k];
    std::ifstream probe(f, std::ios::binary);
    if (!probe) throw InputError(f.string() + ": cannot open: " + std::strerror(errno));
    const auto size = fs::file_size(f);
    if (size == 0) {
      d.empty_frames.push_back(k);
      continue;
    }
    if (lower_extension(f) == ".bin" && size % sizeof(PointXYZI) != 0)
      throw InputError(f.string() + ": size " + std::to_string(size) +
                       " bytes is not a multiple of 16 (truncated scan?)");
    if (lower_extension(f) != ".bin")
      if (const std::string problem = point_cloud_file_problem(f); !problem.empty()) throw InputError(problem);
  }
  // Per-point times: decided by the first non-empty PCD/PLY scan (every scan of a drive comes from
  // the same driver).
  for (std::size_t k = 0; k < files.size(); ++k) {
    if (lower_extension(files[k]) == ".bin") break;
    if (std::find(d.empty_frames.begin(), d.empty_frames.end(), k) != d.empty_frames.end()) continue;
    d.has_point_times = !read_point_cloud_scan(files[k]).point_times.empty();
    break;
  }

  auto check_count = [&](const fs::path& file, std::size_t n, const char* what) {
    if (n != files.size())
      throw InputError(file.string() + ": " + std::to_string(n) + " " + what + " for the " +
                       std::to_string(files.size()) + " scans of " + folder.string() + " (one a scan, in file-name order)");
  };
  if (!config.trajectory.empty()) {
    TrajectoryFile t = read_trajectory(config.trajectory, config.trajectory_format);
    check_count(config.trajectory, t.poses.size(), "poses");
    d.poses = std::move(t.poses);
    d.poses_origin = config.trajectory;
    if (config.times.empty() && !t.times.empty()) {
      d.times = std::move(t.times);
      d.times_origin = config.trajectory;
    }
  }
  if (!config.times.empty()) {
    d.times = read_times(config.times);
    check_count(config.times, d.times.size(), "times");
    d.times_origin = config.times;
  }
  d.reader = std::make_shared<FolderReader>(std::move(files), d.times);
  return d;
}

}  // namespace segmap::io
