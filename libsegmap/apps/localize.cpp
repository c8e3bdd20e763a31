// segmap-localize: segment-based global localization (map-then-query) and online loop
// closure with pose-graph correction on a drive (a KITTI sequence, a folder of scans or a bag), with an optional Scan
// Context baseline on the same queries.

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <sstream>
#include <optional>

#include "segmap/app/scan_source.hpp"
#include "segmap/description/cnn_descriptor.hpp"
#include "segmap/common/timing.hpp"
#include "segmap/app/cli.hpp"
#include "segmap/config/fields.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/io/kitti.hpp"
#include "segmap/localization/segmap_system.hpp"
#include "segmap/localization/map_cloud.hpp"
#include "segmap/localization/map_file.hpp"
#include "segmap/localization/map_tools.hpp"
#include "segmap/localization/query_evaluation.hpp"
#include "segmap/localization/scan_context.hpp"
#include "localize_config.hpp"
#include "localize_map_query.hpp"
#include "localize_odometry.hpp"
#include "localize_online.hpp"
#include "localize_robots.hpp"
#include "localize_timing.hpp"
#include "localize_viewer.hpp"

using namespace segmap;
using segmap::app::Timing;
using segmap::app::timing_summary;
using segmap::app::timings_csv;
namespace fs = std::filesystem;

int main(int argc, char** argv) {
  CLI::App cli{"Localize a drive (KITTI folder, scan folder or bag) against a segment map (map-then-query) or close loops online "
               "with a pose graph; optionally against the Scan Context baseline on the same queries.",
               "segmap-localize"};
  app::CommonOptions common;
  app::ScanSourceOptions source;
  std::string model, out, baseline, odometry, map_out, map_in, map_cloud;
  std::string plot_script =
#ifdef SEGMAP_SOURCE_DIR
      std::string(SEGMAP_SOURCE_DIR) + "/experiments/localize_plots.py";
#else
      "";
#endif
  std::string placement, scan_context_out;
  std::vector<std::string> scan_context_in;
  bool no_plots = false, map_points = false, no_viewer = false;
  int robots = 1;
  app::add_common_options(cli, common);
  app::add_scan_source_options(cli, source,
                               "KITTI dataset folder (holds sequences/ and poses/). The drive's own poses (poses/<seq>.txt, "
                               "--trajectory, a bag's --odometry-topic or --tf-frame) are its ground truth, unless "
                               "--odometry source");
  cli.add_option("--model", model, "TorchScript model from segmap-train (implies --descriptor cnn)");
  app::add_shorthand(cli, common, "--descriptor", "descriptor", "eigen or cnn (overrides the config's 'descriptor')");
  app::add_shorthand(cli, common, "--mode", "mode", "map-query or online (overrides the config's 'mode')");
  cli.add_option("--out", out, "Output folder; required")
      ->check(segmap::app::output_check(segmap::io::OutputKind::Folder));
  cli.add_option("--baseline", baseline, "Also run a scan-descriptor baseline on the same queries: scancontext");
  cli.add_option("--odometry", odometry,
                 "'lidar' (online: LiDAR odometry from the scans, run in the same loop; config section 'odometry'), "
                 "'source' (the drive's own poses are its odometry, e.g. a bag's --odometry-topic; there is no ground "
                 "truth then) or a KITTI poses file of the drive's odometry. Online default: <kitti>/odometry/<seq>.txt "
                 "if present, else lidar; map-query default: ground truth for the queries too");
  cli.add_option("--save-map", map_out,
                 "Write the final segment map to this map file (docs/localization.md, \"Map files\"): map-query the "
                 "map of the map scans, online the loop-closed map")
      ->check(segmap::app::output_check(segmap::io::OutputKind::File));
  cli.add_flag("--map-points", map_points,
               "With --save-map: store the segments' points too (12 bytes a point; sets map.keep_points)");
  cli.add_option("--map", map_in,
                 "A saved map (--save-map) to localize against. map-query: instead of one built from the first "
                 "map_scans scans, every scan is a query. online: the drive's prior, beside its own map (constraints "
                 "against it in the joint pose graph; estimates in the map's frame once linked). The descriptor "
                 "(and model) must be the map's");
  cli.add_option("--map-cloud", map_cloud,
                 "map-query against a segment map segmented from this dense point cloud (.pcd or .ply, e.g. another "
                 "SLAM system's accumulated map; its frame is the world frame of the ground-truth poses) with the "
                 "run's segmentation settings: every scan is a query");
  cli.add_option("--placement", placement,
                 "map-query: x,y,z,yaw_deg, the rigid transform that places the drive's ground truth in the map's frame "
                 "(the placement its town got in segmap-map merge; the map scans too when the map is built here)");
  cli.add_option("--save-scan-context", scan_context_out,
                 "map-query with --baseline scancontext: write the map scans' Scan Context database to this file, for "
                 "later runs against a saved map (--scan-context)")
      ->check(segmap::app::output_check(segmap::io::OutputKind::File));
  cli.add_option("--scan-context", scan_context_in,
                 "map-query with --map and --baseline scancontext: a database of the map's scans (--save-scan-context), "
                 "FILE or FILE@x,y,z,yaw_deg placed like its map in segmap-map merge; repeatable (Scan Context + ICP "
                 "needs the map scans and does not run)");
  cli.add_option("--plot-script", plot_script, "Plotting script run with Debian's /usr/bin/python3")->capture_default_str();
  cli.add_flag("--no-plots", no_plots, "Write only the CSV and text outputs");
  cli.add_flag("--no-viewer", no_viewer, "Do not write viewer/ (the browser viewer; sets viewer.enabled=false)");
  cli.add_option("--robots", robots,
                 "Split the sequence into N simultaneous drives. map-query: one thread each, localized against one "
                 "central map (ground-truth poses; reports associations and the bandwidth table); --mode online: "
                 "the robots drive with their odometry, one joint pose graph corrects them (per-robot and joint "
                 "errors)")
      ->check(CLI::Range(1, 64));

  return app::run(cli, argc, argv, [&] {
    app::set_verbose(common.verbose);
    app::LocalizeRunConfig cfg;
    if (!model.empty()) common.overrides.insert(common.overrides.begin(), "descriptor=cnn");
    if (no_viewer) common.overrides.push_back("viewer.enabled=false");
    if (app::load_or_print(common, cfg)) return 0;
    if (out.empty()) throw ConfigError("--out DIR is required");
    if (!baseline.empty() && baseline != "scancontext")
      throw ConfigError("--baseline '" + baseline + "' is unknown; the one available is: scancontext");
    if (cfg.descriptor == "cnn" && model.empty()) throw ConfigError("descriptor cnn needs --model model.pt");
    if (!map_in.empty() && robots > 1 && cfg.system.mode != "online")
      throw ConfigError("--map with --robots works with --mode online (map-query with several robots builds its own map)");
    if (!map_cloud.empty() && !map_in.empty())
      throw ConfigError("--map-cloud and --map are mutually exclusive: give one prior map");
    if (!map_cloud.empty() && (robots > 1 || cfg.system.mode != "map-query"))
      throw ConfigError("--map-cloud works with --mode map-query only (every scan is a query against the prior cloud)");
    if (map_points && map_out.empty()) throw ConfigError("--map-points needs --save-map FILE");
    if ((!placement.empty() || !scan_context_out.empty() || !scan_context_in.empty()) &&
        (cfg.system.mode != "map-query" || robots > 1))
      throw ConfigError("--placement, --save-scan-context and --scan-context work with --mode map-query (one robot)");
    if (map_points) cfg.system.map.keep_points = true;
    const fs::path outdir(out);
    io::require_writable_dir(outdir);

    std::unique_ptr<description::SegmentDescriber> describer =
        cfg.descriptor == "cnn" ? description::make_cnn_describer(model, cfg.cnn)
                                : description::make_eigen_describer(cfg.eigen);

    const bool source_odometry = odometry == "source";
    io::KittiSequence opened = app::open_scan_source(source);
    if (source_odometry && !opened.has_poses())
      throw InputError(source.describe() + ": --odometry source, but the drive has no poses (--trajectory, "
                       "--odometry-topic or --tf-frame gives them)");
    const io::KittiSequence gt_seq = source_odometry ? opened.without_poses() : opened;
    const std::string sequence = gt_seq.sequence();
    std::vector<std::size_t> frames;
    for (std::size_t i = 0; i < gt_seq.frames().size(); i += static_cast<std::size_t>(cfg.scan_stride))
      frames.push_back(gt_seq.frames()[i]);
    if (cfg.max_scans > 0 && frames.size() > static_cast<std::size_t>(cfg.max_scans))
      frames.resize(static_cast<std::size_t>(cfg.max_scans));
    if (frames.empty()) throw InputError(gt_seq.sequence_dir().string() + ": no scans");
    const bool have_gt = gt_seq.has_poses();

    const bool lidar = odometry == "lidar";
    if (lidar && cfg.system.mode != "online")
      throw ConfigError("--odometry lidar works with --mode online (map-query places its queries with a poses file "
                        "or the ground truth)");
    std::string odom_file = lidar || source_odometry ? "" : odometry;
    bool use_lidar = lidar;
    if (odom_file.empty() && !lidar && !source_odometry && cfg.system.mode == "online") {
      const fs::path def = fs::path(source.kitti) / "odometry" / (sequence + ".txt");
      if (source.is_kitti() && fs::exists(def)) odom_file = def.string();
      else use_lidar = true;
    }
    std::unique_ptr<io::KittiSequence> odom_seq;
    if (source_odometry) {
      odom_seq = std::make_unique<io::KittiSequence>(std::move(opened));
    } else if (!odom_file.empty()) {
      io::KittiReaderConfig rc;
      rc.poses_file = odom_file;
      odom_seq = std::make_unique<io::KittiSequence>(app::open_scan_source(source, rc));
    }
    const io::KittiSequence& drive = odom_seq ? *odom_seq : gt_seq;
    if (!use_lidar && !drive.has_poses())
      throw InputError(source.describe() + ": no poses and no --odometry: map-query needs a pose per scan "
                       "(a KITTI folder's poses/<seq>.txt, --trajectory, --odometry-topic or --tf-frame)");
    app::OdometryChoice odometry_choice;
    odometry_choice.file = use_lidar ? nullptr : &drive;
    odometry_choice.lidar = cfg.odometry;
    odometry_choice.deskew = gt_seq.needs_deskew();
    if (use_lidar) config::validate(cfg.odometry);

    std::vector<Timing> timings;
    std::ostringstream summary;
    summary << "sequence: " << sequence << "\nmode: " << cfg.system.mode << "\ndescriptor: " << describer->name() << "\n";
    std::ostringstream csv;
    const auto wall0 = Clock::now();

    if ((robots > 1 || !map_in.empty()) && cfg.system.mode == "online") {
      // Several robots, or a saved map as the prior of the drive(s): MultiRobotSystem.
      app::RobotsOnlineRunOptions opt;
      opt.robots = robots;
      opt.inter = cfg.multi_robot;
      opt.correct_within_m = cfg.evaluation.correct_within_m;
      opt.map_out = map_out;
      opt.map_points = map_points;
      if (!map_in.empty()) {
        opt.prior = localization::load_map_file(map_in, cfg.system.map);
        localization::check_map_descriptor(map_in, opt.prior->descriptor, describer->signature());
        summary << "map_file: " << map_in << "\nmap_file_scans: " << opt.prior->scan_poses.size() << "\n";
      }
      summary << app::run_robots_online(gt_seq, odometry_choice, frames, cfg.system, *describer, std::move(opt), outdir,
                                        csv, timings);
    } else if (robots > 1) {
      if (!have_gt) throw InputError(source.describe() + ": --robots needs ground-truth poses");
      localization::CentralMapQueryConfig query;
      query.robots = robots;
      query.segmentation = cfg.system.segmentation;
      query.localizer = cfg.system.localizer;
      query.map = cfg.system.map;
      summary << app::run_robots(gt_seq, frames, query, *describer, map_out, csv, timings);
    } else if (cfg.system.mode == "map-query") {
      app::MapQueryRunOptions opt;
      opt.scan_context = cfg.scan_context;
      opt.evaluation = cfg.evaluation;
      opt.map_cloud_config = cfg.map_cloud;
      opt.map_cloud = map_cloud;
      opt.map_in = map_in;
      opt.baseline = baseline;
      opt.map_out = map_out;
      opt.map_points = map_points;
      opt.producer = "segmap-localize map-query, " + source.describe();
      if (!placement.empty()) opt.placement = localization::parse_placement(placement, "--placement").pose();
      opt.scan_context_out = scan_context_out;
      opt.scan_context_in = scan_context_in;
      summary << app::run_map_query(gt_seq, drive, frames, cfg.system, *describer, opt, outdir, csv, timings);
    } else {  // online loop closure
      app::OnlineRunOptions opt;
      opt.correct_within_m = cfg.evaluation.correct_within_m;
      opt.revisit_radius_m = cfg.evaluation.revisit_radius_m;
      opt.export_map = cfg.export_map;
      opt.reconstruction_threshold = cfg.reconstruction_threshold;
      opt.mesh_max_triangles = static_cast<std::size_t>(cfg.mesh_max_triangles);
      opt.map_out = map_out;
      opt.map_points = map_points;
      opt.producer = "segmap-localize online, " + source.describe();
      opt.viewer = cfg.viewer;
      app::DriveOdometry drive_odometry =
          odometry_choice.make(Pose::Identity(), have_gt ? gt_seq.pose_velo(frames.front()) : Pose::Identity());
      summary << app::run_online(gt_seq, drive_odometry, frames, cfg.system, *describer, opt, outdir, csv, timings);
    }

    const io::ScanProblems problems = gt_seq.scan_problems();
    for (const std::string& m : problems.messages()) app::warn(m);
    summary << problems.yaml();
    summary << timing_summary(timings);
    summary << "wall_s: " << std::chrono::duration<double>(Clock::now() - wall0).count() << "\n";
    io::write_file_atomic(outdir / "localizations.csv", csv.str());
    io::write_file_atomic(outdir / "timings.csv", timings_csv(timings));
    io::write_file_atomic(outdir / "summary.yaml", summary.str());
    std::fputs(summary.str().c_str(), stdout);
    if (!no_plots && !plot_script.empty()) app::run_python_script(plot_script, {outdir.string()});
    return 0;
  });
}
