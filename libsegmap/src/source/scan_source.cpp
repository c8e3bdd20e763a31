#include "segmap/app/scan_source.hpp"

#include "segmap/common/error.hpp"
#include "segmap/io/scan_folder.hpp"
#ifdef SEGMAP_HAVE_ROSBAG
#include "segmap/io/rosbag_source.hpp"
#endif

namespace segmap::app {

std::string ScanSourceOptions::describe() const {
  if (!kitti.empty()) return "KITTI " + kitti + " sequence " + sequence;
  if (!scans.empty()) return "scan folder " + scans;
  if (!bag.empty()) return "bag " + bag + " topic " + topic;
  return "no source";
}

void add_scan_source_options(CLI::App& cli, ScanSourceOptions& o, const std::string& kitti_help, bool kitti_options) {
  const std::string g = "Scans (one of --kitti, --scans, --bag)";
  if (kitti_options) {
    cli.add_option("--kitti", o.kitti,
                   kitti_help.empty() ? "KITTI dataset folder (holds sequences/ and poses/)" : kitti_help)
        ->group(g);
    cli.add_option("--sequence", o.sequence, "With --kitti: the sequence id")->capture_default_str()->group(g);
  }
  cli.add_option("--scans", o.scans,
                 "A folder of scans: .bin (KITTI records), .pcd or .ply files, in file-name order")
      ->group(g);
  cli.add_option("--trajectory", o.trajectory,
                 "With --scans: the sensor's pose a scan, in KITTI's (12 numbers a line) or TUM's format "
                 "(t x y z qx qy qz qw)")
      ->group(g);
  cli.add_option("--trajectory-format", o.trajectory_format, "With --trajectory: auto, kitti or tum")
      ->capture_default_str()
      ->group(g);
  cli.add_option("--times", o.times,
                 "With --scans: one time in seconds a line, one a scan (default: a TUM trajectory's, else 10 Hz)")
      ->group(g);
  cli.add_option("--bag", o.bag, "A ROS 1 bag (with --topic)")->group(g);
  cli.add_option("--topic", o.topic, "With --bag: the sensor_msgs/PointCloud2 topic of the scans")->group(g);
  cli.add_option("--odometry-topic", o.odometry_topic,
                 "With --bag: a nav_msgs/Odometry topic whose poses, interpolated at each scan, are the sensor's")
      ->group(g);
  cli.add_option("--tf-frame", o.tf_frame,
                 "With --bag and no --odometry-topic: the sensor poses from the bag's /tf, the cloud's frame in this "
                 "fixed frame (e.g. odom)")
      ->group(g);
  cli.add_option("--motion-compensated", o.motion_compensated,
                 "Whether the scans are motion-compensated: auto (a segmap-simulate sequence whose run stamp says "
                 "sensor.motion_distortion: true is not, nor are scans with per-point times, e.g. a bag's raw sweeps; "
                 "any other is), yes or no (de-skewed with the motion of the poses). Default: the config's, auto")
      ->check(CLI::IsMember({"auto", "yes", "no"}))
      ->group(g);
  cli.add_option("--time-unit", o.time_unit,
                 "With --bag: unit of the clouds' per-point time field (auto: integers ns, floats s; s ms us ns)")
      ->capture_default_str()
      ->group(g);
}

bool bag_sources_available() {
#ifdef SEGMAP_HAVE_ROSBAG
  return true;
#else
  return false;
#endif
}

io::KittiSequence open_scan_source(const ScanSourceOptions& o, const io::KittiReaderConfig& reader_config) {
  io::KittiReaderConfig config = reader_config;
  if (!o.motion_compensated.empty()) config.motion_compensated = o.motion_compensated;
  const int given = int(!o.kitti.empty()) + int(!o.scans.empty()) + int(!o.bag.empty());
  if (given == 0) throw ConfigError("no scans given: use --kitti DIR, --scans DIR or --bag FILE --topic T");
  if (given > 1) throw ConfigError("give one of --kitti, --scans and --bag, not several");
  auto refuse = [](bool set, const char* option, const char* with) {
    if (set) throw ConfigError(std::string(option) + " works with " + with + " only");
  };
  refuse(!o.trajectory.empty() && o.scans.empty(), "--trajectory", "--scans");
  refuse(!o.times.empty() && o.scans.empty(), "--times", "--scans");
  refuse(!o.topic.empty() && o.bag.empty(), "--topic", "--bag");
  refuse(!o.odometry_topic.empty() && o.bag.empty(), "--odometry-topic", "--bag");
  refuse(!o.tf_frame.empty() && o.bag.empty(), "--tf-frame", "--bag");
  if (o.trajectory_format != "auto" && o.trajectory_format != "kitti" && o.trajectory_format != "tum")
    throw ConfigError("--trajectory-format '" + o.trajectory_format + "' is not one of: auto kitti tum");
  if (!o.kitti.empty()) return io::KittiSequence::open(o.kitti, o.sequence, config);
  if (!o.scans.empty()) {
    io::ScanFolderConfig fc;
    fc.trajectory = o.trajectory;
    fc.trajectory_format = o.trajectory_format;
    fc.times = o.times;
    return io::KittiSequence::from_source(io::open_scan_folder(o.scans, fc), config);
  }
  if (o.topic.empty()) throw ConfigError("--bag needs --topic (the PointCloud2 topic of the scans)");
  if (!o.odometry_topic.empty() && !o.tf_frame.empty())
    throw ConfigError("--odometry-topic and --tf-frame both give the poses: choose one");
#ifdef SEGMAP_HAVE_ROSBAG
  io::BagSourceConfig bc;
  bc.topic = o.topic;
  bc.odometry_topic = o.odometry_topic;
  bc.tf_fixed_frame = o.tf_frame;
  bc.time_unit = o.time_unit;
  return io::KittiSequence::from_source(io::open_bag_source(o.bag, bc), config);
#else
  throw ConfigError("--bag: this build reads no bags (ROS 1 was not found when it was configured; "
                    "scripts/install-deps.sh --ros installs it, then re-run cmake)");
#endif
}

}  // namespace segmap::app
