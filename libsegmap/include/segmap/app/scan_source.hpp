#pragma once
// The command-line options that choose a drive's scans, shared by every program that reads a drive
// (segmap-segment, segmap-dataset extract, segmap-odometry, segmap-localize, segmap-convert,
// segmap-kitti-info): exactly one of
//
//   --kitti DIR [--sequence ID]                      a KITTI odometry folder (io/kitti.hpp)
//   --scans DIR [--trajectory FILE [--trajectory-format auto|kitti|tum]] [--times FILE]
//                                                    a folder of .bin/.pcd/.ply scans (io/scan_folder.hpp)
//   --bag FILE --topic T [--odometry-topic T | --tf-frame F] [--time-unit U]
//                                                    a ROS 1 bag (io/rosbag_source.hpp; when built with ROS)
//
// and, for any of them, --motion-compensated auto|yes|no (KittiReaderConfig::motion_compensated).
//
// Library segmap_source (links segmap_pcl, and segmap_rosbag when ROS is installed).

#include <string>

#include <CLI/CLI.hpp>

#include "segmap/common/input_policy.hpp"
#include "segmap/io/kitti.hpp"

namespace segmap::app {

/// What a command line must satisfy, checked before anything is read (policy::Invariant).
inline constexpr policy::Invariant kCommandLineInvariants[] = {
    {"cli.known", "every option and subcommand is one the program has, with a value of its type", policy::Treatment::Error, "unknown|requires|expected|is not|File does not exist|Directory does not exist|is actually a", "app::run"},
    {"cli.subcommand", "a program with subcommands gets one it has", policy::Treatment::Error, "subcommand", "app::run"},
    {"cli.source", "one scan source, and only its own options", policy::Treatment::Error, "give one of|works with|no scans given|needs --topic|choose one", "app::open_scan_source"},
};

struct ScanSourceOptions {
  std::string kitti, sequence = "00";
  std::string scans, trajectory, trajectory_format = "auto", times;
  std::string bag, topic, odometry_topic, tf_frame, time_unit = "auto";
  /// --motion-compensated: auto, yes or no; empty: the reader config's (KittiReaderConfig::motion_compensated).
  std::string motion_compensated;

  bool is_kitti() const { return !kitti.empty(); }
  /// "KITTI /data sequence 00", "scan folder /data/scans", "bag /data/drive.bag topic /points".
  std::string describe() const;
};

/// Adds the options above. `kitti_help` describes --kitti for this program (e.g. what it needs of the
/// folder); without `kitti_options`, --kitti and --sequence are left to the program (segmap-dataset
/// extract reads several sequences of one folder).
void add_scan_source_options(CLI::App& cli, ScanSourceOptions& opts, const std::string& kitti_help = "",
                             bool kitti_options = true);

/// Opens the drive the options name. Throws ConfigError when none or several sources are given,
/// or options of one source are given with another (--topic without --bag, ...), or --bag in a build
/// without ROS; the readers' InputErrors otherwise. `config` goes to the reader (KittiSequence::open or
/// from_source), its motion_compensated replaced by --motion-compensated when that was given.
io::KittiSequence open_scan_source(const ScanSourceOptions& opts, const io::KittiReaderConfig& config = {});

/// Whether this build reads bags.
bool bag_sources_available();

}  // namespace segmap::app
