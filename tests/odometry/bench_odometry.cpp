// bench_odometry: the LiDAR odometry front end alone on a KITTI-format sequence, ms a scan by phase.
//   bench_odometry --kitti DIR [--sequence 00] [--max-scans N] [--repeat R] [--threads T] [--deskew 0|1]
// Each repeat runs the whole sequence from a fresh odometry (the first scan of each run is left out of
// the figures: it only starts the map); prints the medians over all scans of all repeats.

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <vector>

#include <CLI/CLI.hpp>

#include "segmap/common/statistics.hpp"
#include "segmap/io/kitti.hpp"
#include "segmap/odometry/lidar_odometry.hpp"

using namespace segmap;

int main(int argc, char** argv) {
  CLI::App cli{"LiDAR odometry front end: ms a scan by phase", "bench_odometry"};
  std::string root, sequence = "00", metric = "point_to_plane";
  int max_scans = 0, repeat = 3, threads = 2, deskew = -1;
  cli.add_option("--kitti", root, "KITTI folder")->required();
  cli.add_option("--sequence", sequence);
  cli.add_option("--max-scans", max_scans);
  cli.add_option("--repeat", repeat);
  cli.add_option("--threads", threads);
  cli.add_option("--metric", metric);
  cli.add_option("--deskew", deskew, "1 or 0 (default: the reader's rule for the sequence)");
  CLI11_PARSE(cli, argc, argv);
  const auto seq = io::KittiSequence::open(root, sequence);
  std::vector<std::size_t> frames = seq.frames();
  if (max_scans > 0 && frames.size() > std::size_t(max_scans)) frames.resize(std::size_t(max_scans));
  std::vector<PointCloud> scans;
  std::size_t points = 0;
  for (std::size_t f : frames) {
    scans.push_back(seq.read_scan(f, false).points);
    points += scans.back().size();
  }
  odometry::LidarOdometryConfig cfg;
  cfg.threads = threads;
  cfg.metric = metric;
  cfg.deskew = deskew >= 0 ? deskew == 1 : seq.needs_deskew();
  std::vector<double> deskew_ms, down_ms, icp_ms, map_ms, total_ms, wall_ms;
  for (int r = 0; r < repeat; ++r) {
    odometry::LidarOdometry odo(cfg);
    for (std::size_t i = 0; i < scans.size(); ++i) {
      const auto t0 = std::chrono::steady_clock::now();
      const auto res = odo.process(scans[i], seq.time(frames[i]));
      const double wall = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      if (i == 0) continue;
      deskew_ms.push_back(res.deskew_ms), down_ms.push_back(res.downsample_ms), icp_ms.push_back(res.icp_ms);
      map_ms.push_back(res.map_ms), total_ms.push_back(res.total_ms()), wall_ms.push_back(wall);
    }
  }
  std::printf("sequence %s: %zu scans, %.0f points a scan, %d threads, deskew %d, %s, %d repeats\n", sequence.c_str(),
              scans.size(), double(points) / double(scans.size()), threads, int(cfg.deskew), metric.c_str(), repeat);
  std::printf("median ms a scan: deskew %.2f, downsample %.2f, icp %.2f, map %.2f, total %.2f (wall %.2f) -> %.1f scans/s\n",
              median(deskew_ms), median(down_ms), median(icp_ms), median(map_ms), median(total_ms), median(wall_ms),
              1000.0 / median(wall_ms));
  return 0;
}
