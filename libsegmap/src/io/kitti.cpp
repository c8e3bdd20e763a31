#include "segmap/io/kitti.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <mutex>
#include <sstream>

#include "segmap/common/error.hpp"
#include "segmap/common/pose_math.hpp"
#include "segmap/common/printable.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/io/text_numbers.hpp"

namespace segmap::io {

namespace {

constexpr std::size_t kRecordBytes = sizeof(PointXYZI);

std::string format_seconds(double t) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.9g", t);
  return buf;
}

std::string where(const fs::path& file, std::size_t line) {
  return file.string() + ":" + std::to_string(line);
}

Pose pose_from_12(const std::vector<double>& v, std::size_t offset = 0) {
  Pose T = Pose::Identity();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) T.matrix()(r, c) = v[offset + 4 * r + c];
  return T;
}

bool all_finite(const std::vector<double>& v) {
  return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
}

std::vector<std::string> read_lines(const fs::path& path) {
  require_regular_file(path);
  std::ifstream in(path);
  if (!in) throw InputError(path.string() + ": cannot open: " + std::strerror(errno));
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    lines.push_back(line);
  }
  if (in.bad()) throw InputError(path.string() + ": read error");
  // Trailing empty lines are common and harmless.
  while (!lines.empty() && lines.back().find_first_not_of(" \t") == std::string::npos)
    lines.pop_back();
  return lines;
}

std::string format_row(const Eigen::Matrix<double, 3, 4>& m) {
  std::string s;
  char buf[40];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) {
      std::snprintf(buf, sizeof buf, "%.17g", m(r, c));
      if (!s.empty()) s += ' ';
      s += buf;
    }
  return s;
}

// True when there is an entry of that name, also a link that leads nowhere.
bool entry_exists(const fs::path& p) {
  std::error_code ec;
  const auto t = fs::symlink_status(p, ec).type();
  return t != fs::file_type::not_found && t != fs::file_type::none;
}

// A return farther than this from the sensor is not a LiDAR's (the longest-range ones reach about
// 1 km): it is dropped and counted, as non-finite ones are.
constexpr float kMaxReturnM = 1e4f;

// Frame index of "NNNNNN.ext", or nullopt for anything else.
std::optional<std::size_t> frame_of(const fs::path& p, const char* ext) {
  if (p.extension() != ext) return std::nullopt;
  const std::string stem = p.stem().string();
  if (stem.empty() || stem.size() > 12 ||
      !std::all_of(stem.begin(), stem.end(), [](char ch) { return ch >= '0' && ch <= '9'; }))
    return std::nullopt;
  return static_cast<std::size_t>(std::stoull(stem));
}

}  // namespace

std::string frame_name(std::size_t frame) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%06zu", frame);
  return buf;
}

Calibration read_calibration(const fs::path& path) {
  const auto lines = read_lines(path);
  Calibration calib;
  bool have_tr = false;
  std::array<Eigen::Matrix<double, 3, 4>, 4> P;
  int have_p = 0;
  std::vector<double> v;
  std::string bad;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const std::string& line = lines[i];
    if (line.find_first_not_of(" \t") == std::string::npos) continue;
    const auto colon = line.find(':');
    if (colon == std::string::npos)
      throw InputError(where(path, i + 1) + ": expected 'KEY: 12 numbers', got '" + printable(line, 60) + "'");
    std::string key = line.substr(0, colon);
    key.erase(0, key.find_first_not_of(" \t"));
    key.erase(key.find_last_not_of(" \t") + 1);
    if (!parse_numbers(line.substr(colon + 1), v, bad))
      throw InputError(where(path, i + 1) + ": '" + printable(bad, 40) + "' is not a number");
    const bool is_p = key.size() == 2 && key[0] == 'P' && key[1] >= '0' && key[1] <= '3';
    if (key != "Tr" && !is_p) continue;  // other keys (e.g. Tr_imu_velo) are not ours
    if (v.size() != 12)
      throw InputError(where(path, i + 1) + ": " + printable(key) + " needs 12 numbers, found " +
                       std::to_string(v.size()));
    if (!all_finite(v)) throw InputError(where(path, i + 1) + ": " + printable(key) + " has a non-finite value");
    if (key == "Tr") {
      calib.Tr = pose_from_12(v);
      const std::string problem = rigid_transform_problem(calib.Tr.matrix().topRows<3>());
      if (!problem.empty()) throw InputError(where(path, i + 1) + ": Tr is not a rigid transform: " + problem);
      have_tr = true;
    } else {
      P[key[1] - '0'] = pose_from_12(v).matrix().topRows<3>();
      have_p |= 1 << (key[1] - '0');
    }
  }
  if (!have_tr)
    throw InputError(path.string() + ": no 'Tr:' line (the velodyne-to-cam0 calibration is required)");
  if (have_p == 0xF) calib.P = P;
  return calib;
}

PoseList read_poses(const fs::path& path) {
  const auto lines = read_lines(path);
  PoseList poses;
  poses.reserve(lines.size());
  std::vector<double> v;
  std::string bad;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    if (!parse_numbers(lines[i], v, bad))
      throw InputError(where(path, i + 1) + ": '" + printable(bad, 40) + "' is not a number");
    if (v.size() != 12)
      throw InputError(where(path, i + 1) + ": expected 12 numbers (a 3x4 pose), found " +
                       std::to_string(v.size()));
    if (!all_finite(v)) throw InputError(where(path, i + 1) + ": pose has a non-finite value");
    poses.push_back(pose_from_12(v));
    const std::string problem = rigid_transform_problem(poses.back().matrix().topRows<3>());
    if (!problem.empty()) throw InputError(where(path, i + 1) + ": the pose is not a rigid transform: " + problem);
  }
  return poses;
}

std::vector<double> read_times(const fs::path& path) {
  const auto lines = read_lines(path);
  std::vector<double> times;
  times.reserve(lines.size());
  std::vector<double> v;
  std::string bad;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    if (!parse_numbers(lines[i], v, bad))
      throw InputError(where(path, i + 1) + ": '" + printable(bad, 40) + "' is not a number");
    if (v.size() != 1 || !std::isfinite(v[0]))
      throw InputError(where(path, i + 1) + ": expected one finite time in seconds");
    if (!times.empty() && !(v[0] > times.back()))
      throw InputError(where(path, i + 1) + ": time " + format_seconds(v[0]) + " s is not after line " +
                       std::to_string(i) + "'s " + format_seconds(times.back()) + " s: times must increase");
    times.push_back(v[0]);
  }
  return times;
}

PointCloud read_velodyne_bin(const fs::path& path) {
  std::error_code ec;
  const auto size = fs::file_size(path, ec);
  if (ec) throw InputError(path.string() + ": cannot read scan: " + ec.message());
  if (size % kRecordBytes != 0)
    throw InputError(path.string() + ": size " + std::to_string(size) +
                     " bytes is not a multiple of 16 (truncated scan? the last record starts at byte " +
                     std::to_string(size - size % kRecordBytes) + ")");
  PointCloud pts(size / kRecordBytes);
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw InputError(path.string() + ": cannot open: " + std::strerror(errno));
  const std::size_t got = pts.empty() ? 0 : std::fread(pts.data(), kRecordBytes, pts.size(), f);
  std::fclose(f);
  if (got != pts.size())
    throw InputError(path.string() + ": short read at byte " + std::to_string(got * kRecordBytes));
  return pts;
}

std::vector<PointLabel> read_labels(const fs::path& path) {
  std::error_code ec;
  const auto size = fs::file_size(path, ec);
  if (ec) throw InputError(path.string() + ": cannot read labels: " + ec.message());
  if (size % 4 != 0)
    throw InputError(path.string() + ": size " + std::to_string(size) +
                     " bytes is not a multiple of 4 (truncated label file?)");
  std::vector<std::uint32_t> raw(size / 4);
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw InputError(path.string() + ": cannot open: " + std::strerror(errno));
  const std::size_t got = raw.empty() ? 0 : std::fread(raw.data(), 4, raw.size(), f);
  std::fclose(f);
  if (got != raw.size())
    throw InputError(path.string() + ": short read at byte " + std::to_string(got * 4));
  std::vector<PointLabel> labels(raw.size());
  std::transform(raw.begin(), raw.end(), labels.begin(), PointLabel::decode);
  return labels;
}

Pose velo_pose_from_cam0(const Pose& P, const Pose& Tr) { return Tr.inverse() * P * Tr; }
Pose cam0_pose_from_velo(const Pose& T, const Pose& Tr) { return Tr * T * Tr.inverse(); }

struct KittiSequence::ProblemCounter {
  std::mutex mutex;
  ScanProblems p;
};

std::vector<std::string> ScanProblems::messages() const {
  std::vector<std::string> out;
  if (empty_files)
    out.push_back(std::to_string(empty_files) + " scan file(s) are empty (0 bytes; first " + first_empty +
                  "): read as scans without points");
  if (all_nonfinite)
    out.push_back(std::to_string(all_nonfinite) + " scan(s) have no finite return within 10 km (first " +
                  first_all_nonfinite + "): read as scans without points");
  if (scans_with_far)
    out.push_back(std::to_string(far_points) + " returns beyond 10 km of the sensor dropped from " +
                  std::to_string(scans_with_far) + " scan(s) (first " + first_far + ")");
  if (scans_with_nonfinite)
    out.push_back(std::to_string(nonfinite_points) + " non-finite returns dropped from " +
                  std::to_string(scans_with_nonfinite) + " scan(s) (first " + first_nonfinite + ")");
  return out;
}

std::string ScanProblems::yaml() const {
  return "scan_problems: {empty_files: " + std::to_string(empty_files) +
         ", all_nonfinite_scans: " + std::to_string(all_nonfinite) +
         ", scans_with_nonfinite: " + std::to_string(scans_with_nonfinite) +
         ", nonfinite_points: " + std::to_string(nonfinite_points) +
         ", scans_with_far_returns: " + std::to_string(scans_with_far) + ", far_returns: " + std::to_string(far_points) +
         "}\n";
}

ScanProblems KittiSequence::scan_problems() const {
  if (!problems_) return {};
  std::lock_guard<std::mutex> lock(problems_->mutex);
  return problems_->p;
}

KittiSequence KittiSequence::open(const fs::path& root, const std::string& sequence,
                                  const KittiReaderConfig& config) {
  KittiSequence s;
  s.problems_ = std::make_shared<ProblemCounter>();
  s.sequence_ = sequence;
  s.config_ = config;
  s.dir_ = root / "sequences" / sequence;
  const fs::path velo = s.dir_ / "velodyne";
  if (!fs::is_directory(velo)) {
    std::string hint;
    if (fs::is_directory(root / sequence / "velodyne"))
      hint = " (did you pass the 'sequences' folder? --kitti wants the folder that holds it)";
    throw InputError(velo.string() + ": no such folder" + hint);
  }

  // Index scans by file name; check every size now (a stat per file) so that a
  // truncated scan fails at open, naming the file, instead of halfway through a run.
  std::vector<std::pair<std::size_t, std::uintmax_t>> scan_sizes;  // (frame, bytes)
  for (const auto& entry : fs::directory_iterator(velo)) {
    const auto frame = frame_of(entry.path(), ".bin");
    if (!frame) continue;
    if (!entry.is_regular_file())
      throw InputError(entry.path().string() + ": named like a scan but is not a regular file (" +
                       file_kind(entry.path()) + ")");
    const auto size = entry.file_size();
    if (size % kRecordBytes != 0)
      throw InputError(entry.path().string() + ": size " + std::to_string(size) +
                       " bytes is not a multiple of 16 (truncated scan?)");
    s.frames_.push_back(*frame);
    scan_sizes.push_back({*frame, size});
    if (size == 0 && s.problems_->p.empty_files++ == 0) s.problems_->p.first_empty = entry.path().string();
  }
  std::sort(s.frames_.begin(), s.frames_.end());
  std::sort(scan_sizes.begin(), scan_sizes.end());
  if (s.frames_.empty()) throw InputError(velo.string() + ": no NNNNNN.bin scans");
  if (!config.accept_partial_simulation && fs::exists(s.dir_ / kSimulateStampFile) &&
      !fs::exists(s.dir_ / kSimulateDoneFile))
    throw InputError(s.dir_.string() + ": segmap-simulate did not finish writing this sequence (" +
                     std::to_string(s.frames_.size()) + " scans; " + kSimulateStampFile + " without " +
                     kSimulateDoneFile + "): run the same segmap-simulate command again to complete it, or set "
                     "accept_partial_simulation");

  if (config.motion_compensated == "no") {
    s.needs_deskew_ = true;
  } else if (config.motion_compensated == "auto") {
    const fs::path stamp = s.dir_ / kSimulateStampFile;
    s.needs_deskew_ = fs::exists(stamp) && simulated_motion_distortion(stamp).value_or(false);
  } else if (config.motion_compensated != "yes") {
    throw ConfigError("motion_compensated = '" + config.motion_compensated + "' is not one of: auto yes no");
  }

  s.calib_ = read_calibration(s.dir_ / "calib.txt");

  const fs::path times_path = s.dir_ / "times.txt";
  s.times_path_ = times_path;
  if (entry_exists(times_path)) {  // a broken link is an error of read_times, not a missing file
    s.times_ = read_times(times_path);
    if (s.frames_.back() >= s.times_.size())
      throw InputError(times_path.string() + ": has " + std::to_string(s.times_.size()) +
                       " lines but scan " + frame_name(s.frames_.back()) + " needs line " +
                       std::to_string(s.frames_.back() + 1));
  }

  s.poses_path_ = config.poses_file.empty() ? root / "poses" / (sequence + ".txt")
                                            : fs::path(config.poses_file);
  if (!config.poses_file.empty() && !fs::exists(s.poses_path_))
    throw InputError(s.poses_path_.string() + ": poses file not found");
  if (entry_exists(s.poses_path_)) {
    s.poses_cam0_ = read_poses(s.poses_path_);
    if (s.frames_.back() >= s.poses_cam0_.size())
      throw InputError(s.poses_path_.string() + ": has " + std::to_string(s.poses_cam0_.size()) +
                       " poses but scan " + frame_name(s.frames_.back()) + " needs line " +
                       std::to_string(s.frames_.back() + 1));
  }

  // Every label file: a regular file of one uint32 for each record of its scan (labels of frames without
  // a scan, as in an extract of some frames, are not read).
  const fs::path labels = s.dir_ / "labels";
  if (fs::is_directory(labels))
    for (const auto& entry : fs::directory_iterator(labels)) {
      const auto frame = frame_of(entry.path(), ".label");
      if (!frame) continue;
      if (!entry.is_regular_file())
        throw InputError(entry.path().string() + ": named like a label file but is not a regular file (" +
                         file_kind(entry.path()) + ")");
      const auto size = entry.file_size();
      if (size % 4 != 0)
        throw InputError(entry.path().string() + ": size " + std::to_string(size) +
                         " bytes is not a multiple of 4 (truncated label file?)");
      s.has_labels_ = true;
      const auto scan = std::lower_bound(scan_sizes.begin(), scan_sizes.end(), std::make_pair(*frame, std::uintmax_t{0}));
      if (scan != scan_sizes.end() && scan->first == *frame && size / 4 != scan->second / kRecordBytes)
        throw InputError(entry.path().string() + ": " + std::to_string(size / 4) + " labels for the " +
                         std::to_string(scan->second / kRecordBytes) + " records of " +
                         (velo / (frame_name(*frame) + ".bin")).string());
    }
  return s;
}

KittiSequence KittiSequence::from_source(SourceDescription src, const KittiReaderConfig& config) {
  if (!src.reader) throw std::logic_error("KittiSequence::from_source: a source without a reader");
  KittiSequence s;
  s.problems_ = std::make_shared<ProblemCounter>();
  s.reader_ = std::move(src.reader);
  s.sequence_ = src.sequence;
  s.config_ = config;
  s.dir_ = src.location;
  if (src.frames == 0) throw InputError(src.location.string() + ": no scans");
  for (std::size_t f = 0; f < src.frames; ++f) s.frames_.push_back(f);
  for (std::size_t f : src.empty_frames)
    if (s.problems_->p.empty_files++ == 0) s.problems_->p.first_empty = s.reader_->name(f);
  if (config.motion_compensated == "no") {
    s.needs_deskew_ = true;
  } else if (config.motion_compensated == "auto") {
    s.needs_deskew_ = src.has_point_times;
  } else if (config.motion_compensated != "yes") {
    throw ConfigError("motion_compensated = '" + config.motion_compensated + "' is not one of: auto yes no");
  }
  s.times_path_ = src.times_origin.empty() ? src.location : src.times_origin;
  s.times_ = std::move(src.times);
  if (!s.times_.empty()) {
    if (s.times_.size() < src.frames)
      throw InputError(s.times_path_.string() + ": " + std::to_string(s.times_.size()) + " times for " +
                       std::to_string(src.frames) + " scans");
    for (std::size_t i = 0; i < s.times_.size(); ++i) {
      if (!std::isfinite(s.times_[i]))
        throw InputError(s.times_path_.string() + ": the time of scan " + std::to_string(i) + " is not finite");
      if (i > 0 && !(s.times_[i] > s.times_[i - 1]))
        throw InputError(s.times_path_.string() + ": the time of scan " + std::to_string(i) + " (" +
                         std::to_string(s.times_[i]) + " s) is not after the one before (" +
                         std::to_string(s.times_[i - 1]) + " s): times must increase");
    }
  }
  if (!config.poses_file.empty()) {
    s.poses_path_ = config.poses_file;
    if (!fs::exists(s.poses_path_)) throw InputError(s.poses_path_.string() + ": poses file not found");
    s.poses_cam0_ = read_poses(s.poses_path_);
  } else {
    s.poses_path_ = src.poses_origin.empty() ? src.location : src.poses_origin;
    s.poses_cam0_ = std::move(src.poses);
  }
  if (!s.poses_cam0_.empty() && s.poses_cam0_.size() < src.frames)
    throw InputError(s.poses_path_.string() + ": " + std::to_string(s.poses_cam0_.size()) + " poses for " +
                     std::to_string(src.frames) + " scans");
  return s;
}

std::optional<bool> simulated_motion_distortion(const fs::path& stamp) {
  const auto lines = read_lines(stamp);
  bool in_sensor = false;
  const std::string key = "  motion_distortion:";
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const std::string& line = lines[i];
    const auto first = line.find_first_not_of(' ');
    if (first == std::string::npos || line[first] == '#') continue;
    if (first == 0) {
      in_sensor = line.rfind("sensor:", 0) == 0 && line.find_first_not_of(" \t", 7) == std::string::npos;
      continue;
    }
    if (!in_sensor || first != 2 || line.compare(0, key.size(), key) != 0) continue;
    std::string value = line.substr(key.size());
    value.erase(0, value.find_first_not_of(" \t"));
    value.erase(value.find_last_not_of(" \t") + 1);
    if (value == "true") return true;
    if (value == "false") return false;
    throw InputError(where(stamp, i + 1) + ": sensor.motion_distortion is '" + printable(value, 40) +
                     "', expected true or false");
  }
  return std::nullopt;
}

KittiSequence KittiSequence::without_poses() const {
  KittiSequence s = *this;
  s.poses_cam0_.clear();
  return s;
}

const Pose& KittiSequence::pose_cam0(std::size_t frame) const {
  if (frame >= poses_cam0_.size())
    throw InputError(poses_path_.string() + ": no pose for frame " + std::to_string(frame) + " (" +
                     std::to_string(poses_cam0_.size()) + " poses)");
  return poses_cam0_[frame];
}

Pose KittiSequence::pose_velo(std::size_t frame) const {
  return velo_pose_from_cam0(pose_cam0(frame), calib_.Tr);
}

double KittiSequence::time(std::size_t frame) const {
  if (times_.empty()) return 0.1 * static_cast<double>(frame);
  if (frame >= times_.size())
    throw InputError(times_path_.string() + ": no time for frame " + std::to_string(frame));
  return times_[frame];
}

fs::path KittiSequence::scan_path(std::size_t frame) const {
  if (reader_) return fs::path(reader_->name(frame));
  return dir_ / "velodyne" / (frame_name(frame) + ".bin");
}
fs::path KittiSequence::label_path(std::size_t frame) const {
  return dir_ / "labels" / (frame_name(frame) + ".label");
}
bool KittiSequence::has_label_file(std::size_t frame) const {
  return has_labels_ && fs::exists(label_path(frame));
}

Scan KittiSequence::read_scan(std::size_t frame, bool with_labels) const {
  Scan scan;
  scan.frame = frame;
  const fs::path bin = scan_path(frame);
  if (reader_) {
    if (!std::binary_search(frames_.begin(), frames_.end(), frame))
      throw InputError(dir_.string() + ": no scan " + std::to_string(frame) + " (" + std::to_string(frames_.size()) +
                       " scans)");
    RawScan raw = reader_->read(frame);
    scan.points = std::move(raw.points);
    scan.point_times = std::move(raw.point_times);
    if (!scan.point_times.empty() && scan.point_times.size() != scan.points.size())
      throw std::logic_error(bin.string() + ": the reader gave " + std::to_string(scan.point_times.size()) +
                             " point times for " + std::to_string(scan.points.size()) + " points");
  } else {
    scan.points = read_velodyne_bin(bin);
  }
  scan.records_in_file = scan.points.size();
  if (with_labels && has_label_file(frame)) {
    scan.labels = read_labels(label_path(frame));
    if (scan.labels.size() != scan.points.size())  // changed since open
      throw InputError(label_path(frame).string() + ": " + std::to_string(scan.labels.size()) +
                       " labels for the " + std::to_string(scan.points.size()) + " records of " + bin.string());
  }
  // Drop non-finite returns and returns beyond kMaxReturnM, keeping labels aligned.
  std::size_t out = 0, far = 0;
  for (std::size_t i = 0; i < scan.points.size(); ++i) {
    const PointXYZI& p = scan.points[i];
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z) && std::isfinite(p.intensity)) {
      if (!(std::abs(p.x) <= kMaxReturnM && std::abs(p.y) <= kMaxReturnM && std::abs(p.z) <= kMaxReturnM)) {
        ++far;
        continue;
      }
      scan.points[out] = p;
      if (!scan.labels.empty()) scan.labels[out] = scan.labels[i];
      if (!scan.point_times.empty()) scan.point_times[out] = scan.point_times[i];
      ++out;
    } else {
      if (!config_.drop_nonfinite)
        throw InputError(bin.string() + (reader_ ? ": non-finite point " + std::to_string(i)
                                                 : ": non-finite point at byte offset " +
                                                       std::to_string(i * kRecordBytes)));
      if (scan.dropped_nonfinite++ == 0) scan.first_nonfinite_offset = i * kRecordBytes;
    }
  }
  scan.points.resize(out);
  if (!scan.labels.empty()) scan.labels.resize(out);
  if (!scan.point_times.empty()) scan.point_times.resize(out);
  scan.dropped_far = far;
  if ((scan.dropped_nonfinite > 0 || far > 0) && problems_) {
    std::lock_guard<std::mutex> lock(problems_->mutex);
    ScanProblems& p = problems_->p;
    if (scan.dropped_nonfinite > 0) {
      if (p.scans_with_nonfinite++ == 0) p.first_nonfinite = bin.string();
      p.nonfinite_points += scan.dropped_nonfinite;
    }
    if (far > 0) {
      if (p.scans_with_far++ == 0) p.first_far = bin.string();
      p.far_points += far;
    }
    if (out == 0 && p.all_nonfinite++ == 0) p.first_all_nonfinite = bin.string();
  }
  return scan;
}

KittiWriter::KittiWriter(const fs::path& root, const std::string& sequence)
    : root_(root), dir_(root / "sequences" / sequence), sequence_(sequence) {}

void KittiWriter::write_calibration(const Calibration& calib) const {
  std::string text;
  if (calib.P)
    for (int i = 0; i < 4; ++i)
      text += "P" + std::to_string(i) + ": " + format_row((*calib.P)[i]) + "\n";
  text += "Tr: " + format_row(calib.Tr.matrix().topRows<3>()) + "\n";
  write_file_atomic(dir_ / "calib.txt", text);
}

void KittiWriter::write_scan(std::size_t frame, const PointCloud& points) const {
  write_file_atomic(dir_ / "velodyne" / (frame_name(frame) + ".bin"), points.data(),
                    points.size() * kRecordBytes);
}

void KittiWriter::write_labels(std::size_t frame, const std::vector<PointLabel>& labels) const {
  std::vector<std::uint32_t> raw(labels.size());
  std::transform(labels.begin(), labels.end(), raw.begin(), [](PointLabel l) { return l.encode(); });
  write_file_atomic(dir_ / "labels" / (frame_name(frame) + ".label"), raw.data(), raw.size() * 4);
}

void KittiWriter::write_times(const std::vector<double>& times) const {
  std::string text;
  char buf[40];
  for (double t : times) {
    std::snprintf(buf, sizeof buf, "%.6e\n", t);
    text += buf;
  }
  write_file_atomic(dir_ / "times.txt", text);
}

void KittiWriter::write_poses(const PoseList& poses) const {
  write_poses_file(root_ / "poses" / (sequence_ + ".txt"), poses);
}

std::string format_poses(const PoseList& poses) {
  std::string text;
  for (const Pose& P : poses) text += format_row(P.matrix().topRows<3>()) + "\n";
  return text;
}

void write_poses_file(const fs::path& path, const PoseList& poses) {
  write_file_atomic(path, format_poses(poses));
}

}  // namespace segmap::io
