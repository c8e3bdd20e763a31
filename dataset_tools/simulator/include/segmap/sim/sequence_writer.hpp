#pragma once
// Writes a simulated sequence in the KITTI odometry layout (through io::KittiWriter, so
// every file is atomic): calib.txt, times.txt, poses/XX.txt, odometry/XX.txt, then the
// scans and labels, written by a second thread while the next scan is traced. As in KITTI,
// the poses are relative to the first scan (its cam0 pose is the identity); the town's own
// coordinates are those of Simulator::drive().

#include <filesystem>
#include <functional>
#include <string>

#include "segmap/sim/simulator.hpp"

namespace segmap::sim {

struct WriteOptions {
  /// Keep scans whose .bin (and .label) already exist: resuming a run of the same config.
  bool resume = false;
  /// Called after each scan with (done, total); done counts skipped scans too.
  std::function<void(std::size_t, std::size_t)> progress;
};

struct WriteStats {
  std::size_t scans = 0, skipped = 0, points = 0;
  /// Seconds making scans (scene updates, ray casting, returns), waiting for the writer, in total.
  double scan_s = 0, wait_s = 0, total_s = 0;
};

/// Path of the drifting odometry: <root>/odometry/<seq>.txt.
std::filesystem::path odometry_path(const std::filesystem::path& root, const std::string& sequence);

/// Removes the scans and labels of <root>/sequences/<seq> (before a run with another config).
void remove_scans(const std::filesystem::path& root, const std::string& sequence);

WriteStats write_sequence(Simulator& sim, const std::filesystem::path& root, const std::string& sequence,
                          const WriteOptions& options = {});

}  // namespace segmap::sim
