// segmap-convert: a drive from one layout to another (a KITTI sequence, a folder of scan files, a
// ROS 1 bag), so that a bag can go to any tool that wants a folder and a KITTI drive to ROS.

#include <cstdio>
#include <filesystem>
#include <string>

#include "segmap/app/cli.hpp"
#include "segmap/app/progress.hpp"
#include "segmap/app/scan_source.hpp"
#include "segmap/common/error.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/io/kitti.hpp"
#include "segmap/io/point_cloud_file.hpp"
#ifdef SEGMAP_HAVE_ROSBAG
#include "segmap/io/rosbag_source.hpp"
#endif

using namespace segmap;
namespace fs = std::filesystem;

namespace {

std::string format_times(const io::KittiSequence& seq) {
  std::string text;
  char buf[40];
  for (std::size_t f : seq.frames()) {
    std::snprintf(buf, sizeof buf, "%.9f\n", seq.time(f));
    text += buf;
  }
  return text;
}

PoseList velodyne_poses(const io::KittiSequence& seq) {
  PoseList poses;
  for (std::size_t f : seq.frames()) poses.push_back(seq.pose_velo(f));
  return poses;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App cli{"Convert a drive between layouts: a KITTI odometry sequence, a folder of PCD scans, a ROS 1 bag "
               "(sensor_msgs/PointCloud2 scans, nav_msgs/Odometry and /tf poses). Frames are renumbered from 0 in "
               "order; times start at the drive's first.",
               "segmap-convert"};
  app::CommonOptions common;
  app::ScanSourceOptions source;
  std::string to, out, out_sequence = "00";
  app::add_common_options(cli, common);
  app::add_scan_source_options(cli, source);
  cli.add_option("--to", to,
                 "Output layout: kitti (OUT/sequences/<id>/velodyne/*.bin, calib.txt, times.txt, OUT/poses/<id>.txt), "
                 "pcd (OUT/NNNNNN.pcd, OUT/trajectory.txt in KITTI format, OUT/times.txt) or bag (OUT a .bag file)")
      ->required()
      ->check(CLI::IsMember({"kitti", "pcd", "bag"}));
  cli.add_option("--out", out, "Output folder (kitti, pcd) or bag file (bag)")->required()
      ->check(segmap::app::output_check(segmap::io::OutputKind::Either));
  cli.add_option("--out-sequence", out_sequence, "--to kitti: the sequence id to write")->capture_default_str();
#ifdef SEGMAP_HAVE_ROSBAG
  io::BagWriteConfig bag_cfg;
  cli.add_option("--out-topic", bag_cfg.topic, "--to bag: the PointCloud2 topic")->capture_default_str();
  cli.add_option("--out-frame", bag_cfg.frame_id, "--to bag: the clouds' frame_id")->capture_default_str();
  cli.add_option("--out-odometry-topic", bag_cfg.odometry_topic,
                 "--to bag: the nav_msgs/Odometry topic of the poses (empty: none)")
      ->capture_default_str();
  cli.add_option("--out-odometry-frame", bag_cfg.odometry_frame, "--to bag: the odometry's (and /tf's) parent frame")
      ->capture_default_str();
  cli.add_option("--start-time", bag_cfg.start_time_s, "--to bag: the stamp (s) of the drive's time 0")
      ->capture_default_str();
#endif

  return app::run(cli, argc, argv, [&] {
    app::set_verbose(common.verbose);
    io::KittiReaderConfig rcfg;
    if (app::load_or_print(common, rcfg)) return 0;
    // The output is checked before any scan is read.
    const fs::path outp(out);
    if (to == "bag") {
#ifndef SEGMAP_HAVE_ROSBAG
      throw ConfigError("--to bag: this build writes no bags (ROS 1 was not found when it was configured; "
                        "scripts/install-deps.sh --ros installs it, then re-run cmake)");
#endif
      if (fs::is_directory(outp)) throw ConfigError(out + ": --to bag writes a file, and this is a folder");
      io::require_writable_dir(outp.parent_path().empty() ? fs::path(".") : outp.parent_path());
    } else {
      if (fs::exists(outp) && !fs::is_directory(outp)) throw ConfigError(out + ": not a folder");
      io::require_writable_dir(outp);
    }
    const io::KittiSequence seq = app::open_scan_source(source, rcfg);
    const auto& frames = seq.frames();
    std::size_t dropped = 0;

    if (to == "bag") {
#ifdef SEGMAP_HAVE_ROSBAG
      io::write_bag(outp, seq, bag_cfg);
#endif
    } else if (to == "kitti") {
      io::KittiWriter writer(outp, out_sequence);
      io::Calibration calib = seq.calibration();
      writer.write_calibration(calib);
      app::Progress progress("convert", frames.size(), "scans");
      bool point_times = false;
      for (std::size_t k = 0; k < frames.size(); ++k) {
        const io::Scan scan = seq.read_scan(frames[k]);
        point_times |= !scan.point_times.empty();
        dropped += scan.dropped_nonfinite;
        writer.write_scan(k, scan.points);
        if (!scan.labels.empty()) writer.write_labels(k, scan.labels);
        progress.add();
      }
      progress.finish();
      if (point_times)
        app::warn("the scans' per-point times are not kept: KITTI's .bin records hold x y z intensity only (--to pcd "
                  "or --to bag keep them)");
      io::write_file_atomic(writer.sequence_dir() / "times.txt", format_times(seq));
      if (seq.has_poses()) {
        PoseList cam;
        for (std::size_t f : frames) cam.push_back(seq.pose_cam0(f));
        writer.write_poses(cam);
      }
    } else {
      app::Progress progress("convert", frames.size(), "scans");
      for (std::size_t k = 0; k < frames.size(); ++k) {
        const io::Scan scan = seq.read_scan(frames[k], false);
        dropped += scan.dropped_nonfinite;
        io::write_pcd_scan(outp / (io::frame_name(k) + ".pcd"), scan.points, scan.point_times);
        progress.add();
      }
      progress.finish();
      io::write_file_atomic(outp / "times.txt", format_times(seq));
      if (seq.has_poses()) io::write_poses_file(outp / "trajectory.txt", velodyne_poses(seq));
    }
    for (const std::string& m : seq.scan_problems().messages()) app::warn(m);
    if (seq.needs_deskew() && seq.read_scan(frames.front(), false).point_times.empty())
      app::warn("the scans are not motion-compensated and the output does not say so (it has no per-point times): "
                "read it with --motion-compensated no");
    std::printf("converted %zu scans of %s to %s %s%s\n", frames.size(), source.describe().c_str(), to.c_str(),
                out.c_str(), seq.has_poses() ? " (with poses)" : " (no poses)");
    if (dropped) std::printf("non-finite returns dropped: %zu\n", dropped);
    return 0;
  });
}
