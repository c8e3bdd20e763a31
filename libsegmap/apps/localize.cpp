// segmap-localize: segment-based global localization (map-then-query) and online loop
// closure with pose-graph correction on a KITTI-format sequence, with an optional Scan
// Context baseline on the same queries.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <numeric>
#include <sstream>
#include <optional>

#include "segmap/description/cnn_descriptor.hpp"
#include "segmap/common/timing.hpp"
#include "segmap/app/cli.hpp"
#include "segmap/app/progress.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/io/kitti.hpp"
#include "segmap/io/point_cloud_file.hpp"
#include "segmap/localization/localizer.hpp"
#include "segmap/localization/segmap_system.hpp"
#include "segmap/localization/map_cloud.hpp"
#include "segmap/localization/map_file.hpp"
#include "segmap/localization/query_evaluation.hpp"
#include "segmap/localization/scan_context.hpp"
#include "segmap/localization/trajectory_errors.hpp"
#include "localize_csv.hpp"
#include "localize_map_export.hpp"
#include "localize_online.hpp"
#include "localize_robots.hpp"
#include "localize_timing.hpp"

using namespace segmap;
using segmap::app::pose_cols;
using segmap::app::yaw_deg;
using segmap::app::Timing;
using segmap::app::timing_summary;
using segmap::app::timings_csv;
namespace fs = std::filesystem;

namespace {

// The system's keys (mode, map_scans, correct_map, segmentation, localizer, map, loop_closure,
// pose_graph) sit at the top level, as before the system was a library component.
struct LocalizeRunConfig {
  localization::SegMapSystemConfig system;
  int scan_stride = 1;
  int max_scans = 0;
  bool export_map = true;
  double reconstruction_threshold = 0.0;
  int mesh_max_triangles = 3000000;
  std::string descriptor = "eigen";
  description::EigenDescriberConfig eigen;
  description::CnnDescriberConfig cnn;
  localization::ScanContextConfig scan_context;
  localization::QueryEvaluationConfig evaluation;
  localization::MapCloudConfig map_cloud;
  localization::InterRobotConfig multi_robot;

  template <class V>
  void visit(V& v) {
    system.visit(v);
    v.field("scan_stride", scan_stride, "Use every n-th scan of the sequence.", {1, 1000});
    v.field("max_scans", max_scans, "Stop after this many scans in total (0: all).", {0, 100000000});
    v.field("export_map", export_map,
            "online mode: write map.ply (the segment map's points, moved by the pose-graph correction) and, with a "
            "CNN that has a decoder, map_reconstruction.ply (the map decoded from its descriptors). Keeps the "
            "map segments' points in memory.");
    v.field("reconstruction_threshold", reconstruction_threshold,
            "map_reconstruction.ply: a decoded cell is occupied above this probability; 0 keeps, per segment, as "
            "many of the most probable cells as the segment occupies (robust while the decoder's probabilities are "
            "not calibrated: the demo's briefly trained model puts no cell above 0.5).",
            {0.0, 1.0});
    v.field("mesh_max_triangles", mesh_max_triangles,
            "map_mesh.ply (the decoded map as a mesh, coloured by semantic class): at most this many triangles, "
            "the largest segments first (about 13 bytes each, plus 15 per vertex; a briefly trained decoder "
            "gives some 20 triangles per decoded cell); 0: no mesh.",
            {0, 1000000000});
    v.choice("descriptor", descriptor, {"eigen", "cnn"},
             "Segment descriptor: eigenvalue features (no model) or the TorchScript CNN (--model).");
    v.section("eigen", eigen, "Eigenvalue descriptor.");
    v.section("cnn", cnn, "CNN descriptor (LibTorch).");
    v.section("scan_context", scan_context, "Scan Context baseline (--baseline scancontext).");
    v.section("evaluation", evaluation,
              "map-query: revisit queries, recall, precision and the precision-recall curve (pr_curve.csv); "
              "online: revisit scans.");
    v.section("map_cloud", map_cloud,
              "--map-cloud: segmenting a dense prior map cloud into a segment map (docs/localization.md, \"Prior "
              "dense maps\").");
    v.section("multi_robot", multi_robot,
              "--robots N with mode online: inter-robot constraints of the joint pose graph (docs/localization.md, "
              "\"Multi-robot\").");
  }
};


void run_plots(const std::string& script, const fs::path& out) {
  if (script.empty()) return;
  if (!fs::exists(script)) {
    app::warn("plot script " + script + " not found; the CSV files are written, plots skipped");
    return;
  }
  // Debian's python3 has matplotlib; the one first on PATH may not.
  const std::string py = fs::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
  const std::string cmd = py + " '" + script + "' '" + out.string() + "'";
  if (std::system(cmd.c_str()) != 0)
    app::warn("plotting failed (" + cmd + "); is python3-matplotlib installed? The CSV files are kept.");
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App cli{"Localize a KITTI-format drive against a segment map (map-then-query) or close loops online "
               "with a pose graph; optionally against the Scan Context baseline on the same queries.",
               "segmap-localize"};
  app::CommonOptions common;
  std::string root, sequence = "00", model, out, baseline, odometry, map_out, map_in, map_cloud;
  std::string plot_script =
#ifdef SEGMAP_SOURCE_DIR
      std::string(SEGMAP_SOURCE_DIR) + "/experiments/localize_plots.py";
#else
      "";
#endif
  bool no_plots = false, map_points = false;
  int robots = 1;
  app::add_common_options(cli, common);
  cli.add_option("--kitti", root, "KITTI dataset folder (holds sequences/ and poses/); required");
  cli.add_option("--sequence", sequence, "Sequence id")->capture_default_str();
  cli.add_option("--model", model, "TorchScript model from segmap-train (implies --descriptor cnn)");
  app::add_shorthand(cli, common, "--descriptor", "descriptor", "eigen or cnn (overrides the config's 'descriptor')");
  app::add_shorthand(cli, common, "--mode", "mode", "map-query or online (overrides the config's 'mode')");
  cli.add_option("--out", out, "Output folder; required");
  cli.add_option("--baseline", baseline, "Also run a scan-descriptor baseline on the same queries: scancontext");
  cli.add_option("--odometry", odometry,
                 "KITTI poses file of the drive's odometry (online default: <kitti>/odometry/<seq>.txt if present; "
                 "map-query default: ground truth for the queries too)");
  cli.add_option("--save-map", map_out,
                 "Write the final segment map to this map file (docs/localization.md, \"Map files\"): map-query the "
                 "map of the map scans, online the loop-closed map");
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
  cli.add_option("--plot-script", plot_script, "Plotting script run with Debian's /usr/bin/python3")->capture_default_str();
  cli.add_flag("--no-plots", no_plots, "Write only the CSV and text outputs");
  cli.add_option("--robots", robots,
                 "Split the sequence into N simultaneous drives. map-query: one thread each, localized against one "
                 "central map (ground-truth poses; reports associations and the bandwidth table); --mode online: "
                 "the robots drive with their odometry, one joint pose graph corrects them (per-robot and joint "
                 "errors)")
      ->check(CLI::Range(1, 64));

  return app::run(cli, argc, argv, [&] {
    app::set_verbose(common.verbose);
    LocalizeRunConfig cfg;
    if (!model.empty()) common.overrides.insert(common.overrides.begin(), "descriptor=cnn");
    if (app::load_or_print(common, cfg)) return 0;
    if (root.empty()) throw ConfigError("--kitti DIR is required (the folder that holds sequences/)");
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
    if (map_points) cfg.system.map.keep_points = true;
    const fs::path outdir(out);
    fs::create_directories(outdir);

    std::unique_ptr<description::SegmentDescriber> describer =
        cfg.descriptor == "cnn" ? description::make_cnn_describer(model, cfg.cnn)
                                : description::make_eigen_describer(cfg.eigen);

    const auto gt_seq = io::KittiSequence::open(root, sequence);
    std::vector<std::size_t> frames;
    for (std::size_t i = 0; i < gt_seq.frames().size(); i += static_cast<std::size_t>(cfg.scan_stride))
      frames.push_back(gt_seq.frames()[i]);
    if (cfg.max_scans > 0 && frames.size() > static_cast<std::size_t>(cfg.max_scans))
      frames.resize(static_cast<std::size_t>(cfg.max_scans));
    if (frames.empty()) throw InputError(gt_seq.sequence_dir().string() + ": no scans");
    const bool have_gt = gt_seq.has_poses();

    std::string odom_file = odometry;
    if (odom_file.empty() && cfg.system.mode == "online") {
      const fs::path def = fs::path(root) / "odometry" / (sequence + ".txt");
      if (fs::exists(def)) odom_file = def.string();
      else app::warn("no odometry file (" + def.string() + "); the online run uses the ground-truth poses as odometry");
    }
    std::unique_ptr<io::KittiSequence> odom_seq;
    if (!odom_file.empty()) {
      io::KittiReaderConfig rc;
      rc.poses_file = odom_file;
      odom_seq = std::make_unique<io::KittiSequence>(io::KittiSequence::open(root, sequence, rc));
    }
    const io::KittiSequence& drive = odom_seq ? *odom_seq : gt_seq;
    if (!drive.has_poses())
      throw InputError(gt_seq.sequence_dir().string() + ": no poses (poses/" + sequence +
                       ".txt) and no --odometry: segmap-localize needs a pose per scan");

    std::vector<Timing> timings;
    std::ostringstream summary;
    summary << "sequence: " << sequence << "\nmode: " << cfg.system.mode << "\ndescriptor: " << describer->name() << "\n";
    std::ostringstream csv;
    const auto wall0 = Clock::now();

    if ((robots > 1 || !map_in.empty()) && cfg.system.mode == "online") {
      // Several robots, or a saved map as the prior of the drive(s): MultiRobotSystem.
      std::optional<localization::MapFile> prior;
      if (!map_in.empty()) {
        prior = localization::load_map_file(map_in, cfg.system.map);
        localization::check_map_descriptor(map_in, prior->descriptor, describer->signature());
        summary << "map_file: " << map_in << "\nmap_file_scans: " << prior->scan_poses.size() << "\n";
      }
      summary << app::run_robots_online(robots, gt_seq, drive, frames, cfg.system, cfg.multi_robot,
                                        cfg.evaluation.correct_within_m, *describer, outdir, csv, timings, map_out,
                                        map_points, std::move(prior));
    } else if (robots > 1) {
      if (!have_gt) throw InputError("--robots needs ground-truth poses (poses/" + sequence + ".txt)");
      summary << app::run_robots(robots, gt_seq, frames, cfg.system.localizer, cfg.system.segmentation,
                                 cfg.system.map, *describer, map_out, csv, timings);
    } else if (cfg.system.mode == "map-query") {
      std::optional<localization::MapFile> saved;
      std::string cloud_summary;
      if (!map_cloud.empty()) {
        // A prior dense cloud: segmented into a map-query map with no map scans (map_cloud.hpp).
        const auto t0 = Clock::now();
        io::PointCloudFile file = io::read_point_cloud_file(map_cloud, cfg.map_cloud.drop_non_finite);
        if (file.non_finite > 0)
          app::warn(map_cloud + ": dropped " + std::to_string(file.non_finite) +
                    " points with a non-finite coordinate (map_cloud.drop_non_finite)");
        localization::MapCloudReport mc;
        saved.emplace();
        saved->descriptor = describer->signature();
        saved->map = localization::segment_map_cloud(file.points, cfg.map_cloud, cfg.system.segmentation,
                                                     cfg.system.localizer, *describer, cfg.system.map, &mc);
        if (saved->map.size() == 0)
          throw InputError(map_cloud + ": segmenting the cloud (" + std::to_string(mc.points) +
                           " points) gave no segment; check the segmentation settings and the cloud's units");
        saved->scan_poses = mc.virtual_poses;  // the tiles' virtual scans (--save-map stores them)
        std::ostringstream cs;
        cs << "map_cloud: " << map_cloud << "\nmap_cloud_format: " << file.format << "\nmap_cloud_points: " << mc.points
           << "\nmap_cloud_non_finite_points: " << file.non_finite << "\nmap_cloud_tiles: " << mc.tiles_segmented
           << "\nmap_cloud_segments_completed: " << mc.segments_completed
           << "\nmap_cloud_segments_owned: " << mc.segments_owned << "\nmap_cloud_segments: " << saved->map.size()
           << "\nmap_cloud_rejected_vehicles: " << mc.rejected_vehicles << "\nmap_cloud_s: " << ms_since(t0) / 1000.0
           << "\nmap_cloud_revisits: every query (no map scans; the prior is taken to cover the drive)\n";
        cloud_summary = cs.str();
        if (!baseline.empty()) throw ConfigError("--baseline needs the map's scans; it does not run with --map-cloud");
      } else if (!map_in.empty()) {
        saved = localization::load_map_file(map_in, cfg.system.map);
        localization::check_map_descriptor(map_in, saved->descriptor, describer->signature());
        if (saved->scan_poses.empty())
          throw InputError(map_in + ": the map file holds no scan poses; map-query evaluates revisits against them");
        if (!baseline.empty()) throw ConfigError("--baseline needs the map's scans; it does not run with --map");
      }
      if (!have_gt)
        throw InputError("map-query needs ground-truth poses (poses/" + sequence + ".txt) " +
                         (saved ? "to evaluate the queries" : "for the map"));
      const std::size_t n_map = saved ? 0 : std::min(frames.size(), static_cast<std::size_t>(cfg.system.map_scans));
      if (!saved && n_map == 0) throw ConfigError("map_scans = 0 builds no map; give a saved map with --map FILE");
      if (n_map == frames.size() && map_out.empty())
        throw ConfigError("map_scans = " + std::to_string(cfg.system.map_scans) + " leaves no queries among " +
                          std::to_string(frames.size()) + " scans; lower it (--set map_scans=N), or save the map "
                          "(--save-map FILE) to build a map only");
      localization::ScanContextDatabase sc(cfg.scan_context);
      const bool with_sc = baseline == "scancontext";
      // The queries are verified down to the precision-recall curve's lowest threshold; a query is
      // localized at the configured one. The clique and its pose do not depend on the threshold
      // (exact maximum clique), so every point of the curve is what a run at that threshold gives.
      const int min_consistent = cfg.system.localizer.verification.min_consistent;
      const int verified_down_to = std::min(min_consistent, cfg.evaluation.pr_min_consistent);
      localization::SegMapSystemConfig sys_cfg = cfg.system;
      sys_cfg.map_scans = static_cast<int>(n_map);
      localization::SegMapSystem system(sys_cfg, *describer, verified_down_to,
                                        saved ? std::optional<recognition::SegmentMap>(std::move(saved->map))
                                              : std::nullopt);
      {
        app::Progress prog("map", n_map, "scans");
        for (std::size_t i = 0; i < n_map; ++i) {
          const std::size_t f = frames[i];
          const io::Scan scan = gt_seq.read_scan(f);
          const Pose T = gt_seq.pose_velo(f);
          system.process({&scan.points, &scan.labels, T, gt_seq.time(f), f, T});
          if (with_sc) sc.add(scan.points, T);
          prog.add();
        }
        system.finish_map();
        prog.finish();
        summary << "rejected_vehicles: " << system.rejected_vehicles() << "\n";
      }
      const recognition::SegmentMap& map = system.map();
      const auto rep = map.size_report();
      summary << "map_scans: " << n_map << "\nmap_segments: " << map.size() << "\nmap_raw_points_kB: "
              << rep.raw_point_bytes / 1000.0 << "\nmap_descriptors_kB: " << rep.descriptor_bytes / 1000.0
              << "\nmap_compression: " << rep.compression() << "\n";
      // Revisit classification: each query's true distance to the nearest map scan's true position,
      // and whether it drives the other way (heading against that scan's). A saved map brings the
      // poses of its scans.
      PoseList map_poses = saved ? saved->scan_poses : PoseList{}, query_poses;
      for (std::size_t i = 0; i < frames.size(); ++i)
        (i < n_map ? map_poses : query_poses).push_back(gt_seq.pose_velo(frames[i]));
      // A prior cloud has no map scans: every query counts as a revisit (the prior is taken to
      // cover the drive), so the revisit figures equal those over all queries.
      const PoseList revisit_poses = map_cloud.empty() ? map_poses : query_poses;
      if (!cloud_summary.empty()) summary << cloud_summary;
      else if (saved) summary << "map_file: " << map_in << "\nmap_file_scans: " << map_poses.size() << "\n";
      if (!map_out.empty())
        localization::save_map_file(map_out, map, describer->signature(), map_poses, map_points,
                                    "segmap-localize map-query, " + root + " sequence " + sequence);
      const std::vector<localization::QueryRevisit> revisits =
          localization::classify_revisits(revisit_poses, query_poses, cfg.evaluation);

      const bool with_sc_icp = with_sc && cfg.scan_context.icp.enabled;
      csv << "query_frame,method,localized,x,y,z,qx,qy,qz,qw,inliers,error_m,rotation_error_deg,score,nearest_map_m,"
             "true_x,true_y,true_z,heading_difference_deg,opposite_direction\n";
      std::vector<localization::QueryOutcome> seg_out, sc_out, sci_out;
      std::size_t attempts = 0, n_queries = 0, sc_refined = 0;
      auto row = [&](std::size_t f, const char* method, bool localized, const Pose* est, const Pose& gt,
                     double inliers, double score, const localization::QueryRevisit& rv,
                     localization::QueryOutcome& o) {
        const double nearest = rv.nearest.distance_m;
        o.nearest_map_m = nearest;
        o.opposite_direction = rv.opposite_direction;
        o.score = score;
        csv << f << "," << method << "," << (localized ? 1 : 0) << ",";
        char tail[192];
        std::snprintf(tail, sizeof(tail), ",%.6g,%.3f,%.3f,%.3f,%.3f,%.1f,%d\n", score, nearest, gt.translation().x(),
                      gt.translation().y(), gt.translation().z(), rv.heading_difference_deg,
                      rv.opposite_direction ? 1 : 0);
        if (est) {
          o.has_estimate = true;
          o.error_m = (est->translation() - gt.translation()).norm();
          o.yaw_error_deg = yaw_deg(*est, gt);
          pose_cols(csv, *est);
          csv << "," << inliers << "," << o.error_m << "," << o.yaw_error_deg << tail;
        } else {
          csv << ",,,,,,," << inliers << ",," << tail;
        }
      };
      app::Progress prog("queries", frames.size() - n_map, "scans");
      for (std::size_t i = n_map; i < frames.size(); ++i, ++n_queries) {
        const std::size_t f = frames[i];
        const localization::QueryRevisit& revisit = revisits[i - n_map];
        Timing tm;
        tm.frame = f;
        auto t0 = Clock::now();
        const io::Scan scan = gt_seq.read_scan(f);
        tm.io_ms = ms_since(t0);
        const Pose od = drive.pose_velo(f);
        const Pose gt = gt_seq.pose_velo(f);
        const localization::ScanReport q = system.process({&scan.points, &scan.labels, od, gt_seq.time(f), f, gt});
        const localization::LocalizationResult& r = q.localization;
        tm.t = q.timings;
        attempts += r.attempted ? 1 : 0;
        seg_out.emplace_back();
        row(f, "segmap", q.localized, r.accepted ? &q.T_world_sensor : nullptr, gt, double(r.clique_size),
            double(r.clique_size), revisit, seg_out.back());
        if (with_sc) {
          t0 = Clock::now();
          const auto m = sc.query(localization::make_scan_context(scan.points, cfg.scan_context));
          tm.baseline_ms = ms_since(t0);
          // Every query has a best map scan (distance < 1: some column pair was compared); it is
          // accepted when its distance is within max_distance (m.found).
          const bool has = sc.size() > 0 && m.distance < 1.0;
          const Pose sc_est = has ? sc.estimated_pose(m) : Pose::Identity();
          sc_out.emplace_back();
          row(f, "scancontext", m.found, has ? &sc_est : nullptr, gt, 0, m.distance, revisit, sc_out.back());
          if (with_sc_icp) {
            t0 = Clock::now();
            Pose ref = sc_est;
            if (has) {
              const io::Scan map_scan = gt_seq.read_scan(frames[m.map_index], false);
              const auto rf = localization::refine_match_icp(scan.points, map_scan.points, sc.pose(m.map_index),
                                                             m.yaw_rad, cfg.scan_context.icp);
              ref = rf.T_w_query;
              sc_refined += rf.refined ? 1 : 0;
            }
            tm.baseline_icp_ms = ms_since(t0);
            sci_out.emplace_back();
            row(f, "scancontext_icp", m.found, has ? &ref : nullptr, gt, 0, m.distance, revisit, sci_out.back());
          }
        }
        timings.push_back(tm);
        prog.add();
      }
      prog.finish();
      using localization::ScoreOrder;
      const auto& ev = cfg.evaluation;
      std::string pr = localization::pr_curve_csv_header(ev);
      std::size_t non_finite = 0;
      auto report = [&](const char* name, const std::vector<localization::QueryOutcome>& o, double threshold,
                        ScoreOrder order, const std::vector<double>& thresholds) {
        const auto s = localization::summarize_queries(o, threshold, order, ev);
        non_finite += s.non_finite;
        summary << name << ": " << localization::query_summary_yaml(s, ev);
        pr += localization::pr_curve_csv_rows(name, localization::precision_recall_curve(o, thresholds, order, ev));
        return s;
      };
      const auto all = localization::summarize_queries(seg_out, min_consistent, ScoreOrder::kHigherAccepts, ev);
      char buf[512];
      std::snprintf(buf, sizeof(buf),
                    "evaluation: {revisit_radius_m: %g, revisit_radius_paper_m: %g, correct_within_m: %g, "
                    "precise_within_m: %g, opposite_heading_deg: %g}\nqueries: %zu\nrevisit_queries: %zu\n"
                    "revisit_queries_same: %zu\nrevisit_queries_opposite: %zu\nrevisit_queries_paper: %zu\n"
                    "attempted: %zu\n",
                    ev.revisit_radius_m, ev.revisit_radius_paper_m, ev.correct_within_m, ev.precise_within_m,
                    ev.opposite_heading_deg, n_queries, all.revisit, all.revisit_same, all.revisit_opposite,
                    all.revisit_paper, attempts);
      summary << buf;
      report("segmap", seg_out, min_consistent, ScoreOrder::kHigherAccepts,
             localization::clique_thresholds(seg_out, verified_down_to));
      if (with_sc) {
        const auto th = localization::distance_thresholds(cfg.scan_context.max_distance);
        report("scancontext", sc_out, cfg.scan_context.max_distance, ScoreOrder::kLowerAccepts, th);
        if (with_sc_icp) {
          report("scancontext_icp", sci_out, cfg.scan_context.max_distance, ScoreOrder::kLowerAccepts, th);
          summary << "scancontext_icp_refined: " << sc_refined << "\n";
        }
      }
      if (non_finite > 0)
        app::warn(std::to_string(non_finite) +
                  " accepted estimates have a non-finite position error: counted as non_finite_errors in "
                  "summary.yaml, not as localized");
      io::write_file_atomic(outdir / "pr_curve.csv", pr);
    } else {  // online loop closure
      app::OnlineRunOptions opt;
      opt.correct_within_m = cfg.evaluation.correct_within_m;
      opt.revisit_radius_m = cfg.evaluation.revisit_radius_m;
      opt.export_map = cfg.export_map;
      opt.reconstruction_threshold = cfg.reconstruction_threshold;
      opt.mesh_max_triangles = static_cast<std::size_t>(cfg.mesh_max_triangles);
      opt.map_out = map_out;
      opt.map_points = map_points;
      opt.producer = "segmap-localize online, " + root + " sequence " + sequence;
      summary << app::run_online(gt_seq, drive, frames, cfg.system, *describer, opt, outdir, csv, timings);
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
    if (!no_plots) run_plots(plot_script, outdir);
    return 0;
  });
}
