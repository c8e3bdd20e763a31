#include "segmap/sim/sequence_writer.hpp"

#include <chrono>
#include <condition_variable>
#include <deque>
#include <exception>
#include <mutex>
#include <thread>

#include "segmap/common/error.hpp"

namespace segmap::sim {

namespace fs = std::filesystem;

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// A writer thread with a short queue: the tracing never waits for the disk unless it is 3 scans ahead.
class AsyncWriter {
 public:
  AsyncWriter(const io::KittiWriter& w, bool labels) : writer_(w), labels_(labels), thread_([this] { run(); }) {}
  ~AsyncWriter() { close(); }

  /// Returns the seconds spent waiting for room.
  double push(ScanData&& s) {
    const auto t0 = std::chrono::steady_clock::now();
    std::unique_lock<std::mutex> lock(m_);
    room_.wait(lock, [&] { return queue_.size() < 3 || error_; });
    if (error_) std::rethrow_exception(error_);
    queue_.push_back(std::move(s));
    ready_.notify_one();
    return seconds_since(t0);
  }

  void close() {
    {
      std::lock_guard<std::mutex> lock(m_);
      if (closed_) return;
      closed_ = true;
    }
    ready_.notify_one();
    thread_.join();
  }

  void rethrow() {
    if (error_) std::rethrow_exception(error_);
  }

 private:
  void run() {
    while (true) {
      ScanData s;
      {
        std::unique_lock<std::mutex> lock(m_);
        ready_.wait(lock, [&] { return !queue_.empty() || closed_; });
        if (queue_.empty()) return;
        s = std::move(queue_.front());
        queue_.pop_front();
      }
      try {
        // Labels first: a scan whose .bin exists is complete (resume checks the .bin last).
        if (labels_) writer_.write_labels(s.frame, s.labels);
        writer_.write_scan(s.frame, s.points);
      } catch (...) {
        std::lock_guard<std::mutex> lock(m_);
        error_ = std::current_exception();
        queue_.clear();
      }
      room_.notify_one();
    }
  }

  const io::KittiWriter& writer_;
  bool labels_;
  std::mutex m_;
  std::condition_variable ready_, room_;
  std::deque<ScanData> queue_;
  std::exception_ptr error_;
  bool closed_ = false;
  std::thread thread_;
};

}  // namespace

fs::path odometry_path(const fs::path& root, const std::string& sequence) {
  return root / "odometry" / (sequence + ".txt");
}

void remove_scans(const fs::path& root, const std::string& sequence) {
  const fs::path dir = root / "sequences" / sequence;
  std::error_code ec;
  for (const char* sub : {"velodyne", "labels"}) {
    fs::remove_all(dir / sub, ec);
    if (ec) throw OutputError("cannot remove " + (dir / sub).string() + ": " + ec.message());
  }
}

WriteStats write_sequence(Simulator& sim, const fs::path& root, const std::string& sequence, const WriteOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  WriteStats st;
  const std::size_t n = sim.num_scans();
  io::KittiWriter writer(root, sequence);
  const io::Calibration calib = kitti_calibration();
  writer.write_calibration(calib);
  writer.write_times(std::vector<double>(sim.drive().times.begin(), sim.drive().times.begin() + static_cast<std::ptrdiff_t>(n)));
  // Like KITTI, poses are relative to the first scan (cam0's pose of scan 0 is the identity), unless
  // output.town_frame asks for the town's frame.
  PoseList cam0, odo_cam0;
  const PoseList odo = sim.odometry();
  const bool relative = n && !sim.config().output.town_frame;
  const Pose origin = relative ? sim.drive().poses[0].inverse() : Pose::Identity();
  for (std::size_t k = 0; k < n; ++k) {
    cam0.push_back(io::cam0_pose_from_velo(origin * sim.drive().poses[k], calib.Tr));
    odo_cam0.push_back(io::cam0_pose_from_velo(origin * odo[k], calib.Tr));
  }
  if (relative) cam0[0] = odo_cam0[0] = Pose::Identity();  // exactly, not Tr Tr^-1 in floating point
  writer.write_poses(cam0);
  io::write_poses_file(odometry_path(root, sequence), odo_cam0);

  const bool labels = sim.config().output.labels;
  AsyncWriter async(writer, labels);
  for (std::size_t k = 0; k < n; ++k) {
    const fs::path bin = writer.sequence_dir() / "velodyne" / (io::frame_name(k) + ".bin");
    const fs::path lab = writer.sequence_dir() / "labels" / (io::frame_name(k) + ".label");
    if (opt.resume && fs::exists(bin) && (!labels || fs::exists(lab))) {
      ++st.skipped;
    } else {
      const auto ts = std::chrono::steady_clock::now();
      ScanData s;
      sim.make_scan(k, s);
      st.scan_s += seconds_since(ts);
      st.points += s.points.size();
      st.wait_s += async.push(std::move(s));
      ++st.scans;
    }
    if (opt.progress) opt.progress(k + 1, n);
  }
  async.close();
  async.rethrow();
  st.total_s = seconds_since(t0);
  return st;
}

}  // namespace segmap::sim
