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
#include <thread>

#include "segmap/app/cli.hpp"
#include "segmap/app/progress.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/io/kitti.hpp"
#include "segmap/localization/localizer.hpp"
#include "segmap/localization/loop_closer.hpp"
#include "segmap/localization/query_evaluation.hpp"
#include "segmap/localization/scan_context.hpp"
#include "segmap/localization/trajectory_errors.hpp"
#include "localize_map_export.hpp"
#include "localize_timing.hpp"

using namespace segmap;
using segmap::app::median;
using segmap::app::percentile;
using segmap::app::Timing;
using segmap::app::timing_summary;
using segmap::app::timings_csv;
namespace fs = std::filesystem;

namespace {

struct LocalizeRunConfig {
  std::string mode = "map-query";
  int map_scans = 3000;
  int scan_stride = 1;
  int max_scans = 0;
  bool export_map = true;
  double reconstruction_threshold = 0.0;
  int mesh_max_triangles = 3000000;
  std::string descriptor = "eigen";
  localization::EigenDescriberConfig eigen;
  description::CnnDescriberConfig cnn;
  segmentation::SegmentationPipelineConfig segmentation;
  localization::LocalizerConfig localizer;
  recognition::SegmentMapConfig map;
  localization::LoopCloserConfig loop_closure;
  localization::PoseGraphConfig pose_graph;
  localization::ScanContextConfig scan_context;
  localization::QueryEvaluationConfig evaluation;

  template <class V>
  void visit(V& v) {
    v.choice("mode", mode, {"map-query", "online"},
             "map-query: map from the first map_scans scans (ground-truth poses), queries from the rest; "
             "online: loop closure with pose-graph correction over the whole drive.");
    v.field("map_scans", map_scans, "map-query: scans (after the stride) that build the map (paper: 3000).",
            {1, 100000000});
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
    v.section("segmentation", segmentation, "Segmentation pipeline.");
    v.section("localizer", localizer, "Retrieval and verification.");
    v.section("map", map, "Segment map.");
    v.section("loop_closure", loop_closure, "Online mode: loop closures.");
    v.section("pose_graph", pose_graph, "Online mode: pose graph.");
    v.section("scan_context", scan_context, "Scan Context baseline (--baseline scancontext).");
    v.section("evaluation", evaluation,
              "map-query: revisit queries, recall, precision and the precision-recall curve (pr_curve.csv); "
              "online: revisit scans.");
  }
};

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

double yaw_deg(const Pose& a, const Pose& b) {
  const Eigen::AngleAxisd aa((a.inverse() * b).rotation());
  return aa.angle() * 180.0 / M_PI;
}

void pose_cols(std::ostringstream& os, const Pose& p) {
  const Eigen::Quaterniond q(p.rotation());
  char buf[256];
  std::snprintf(buf, sizeof(buf), "%.4f,%.4f,%.4f,%.6f,%.6f,%.6f,%.6f", p.translation().x(), p.translation().y(),
                p.translation().z(), q.x(), q.y(), q.z(), q.w());
  os << buf;
}

std::string errors_yaml(const char* name, const localization::KittiErrors& e) {
  char buf[256];
  std::snprintf(buf, sizeof(buf), "%s: {translation_percent: %.3f, rotation_deg_per_m: %.5f, segments: %zu}\n", name,
                e.translation_percent, e.rotation_deg_per_m, e.segments);
  return buf;
}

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
  std::string root, sequence = "00", model, descriptor, mode, out, baseline, odometry, map_out;
  std::string plot_script =
#ifdef SEGMAP_SOURCE_DIR
      std::string(SEGMAP_SOURCE_DIR) + "/experiments/localize_plots.py";
#else
      "";
#endif
  bool no_plots = false;
  int robots = 1;
  app::add_common_options(cli, common);
  cli.add_option("--kitti", root, "KITTI dataset folder (holds sequences/ and poses/); required");
  cli.add_option("--sequence", sequence, "Sequence id")->capture_default_str();
  cli.add_option("--model", model, "TorchScript model from segmap-train (implies --descriptor cnn)");
  cli.add_option("--descriptor", descriptor, "eigen or cnn (overrides the config's 'descriptor')");
  cli.add_option("--mode", mode, "map-query or online (overrides the config's 'mode')");
  cli.add_option("--out", out, "Output folder; required");
  cli.add_option("--baseline", baseline, "Also run a scan-descriptor baseline on the same queries: scancontext");
  cli.add_option("--odometry", odometry,
                 "KITTI poses file of the drive's odometry (online default: <kitti>/odometry/<seq>.txt if present; "
                 "map-query default: ground truth for the queries too)");
  cli.add_option("--save-map", map_out, "Write the final segment map to this file");
  cli.add_option("--plot-script", plot_script, "Plotting script run with Debian's /usr/bin/python3")->capture_default_str();
  cli.add_flag("--no-plots", no_plots, "Write only the CSV and text outputs");
  cli.add_option("--robots", robots,
                 "Split the sequence into N simultaneous drives, one thread each, localized against one central "
                 "map (ground-truth poses; reports associations and the bandwidth table)")
      ->check(CLI::Range(1, 64));

  return app::run(cli, argc, argv, [&] {
    app::set_verbose(common.verbose);
    LocalizeRunConfig cfg;
    if (!model.empty()) common.overrides.insert(common.overrides.begin(), "descriptor=cnn");
    if (!descriptor.empty()) common.overrides.push_back("descriptor=" + descriptor);
    if (!mode.empty()) common.overrides.push_back("mode=" + mode);
    if (app::load_or_print(common, cfg)) return 0;
    if (root.empty()) throw ConfigError("--kitti DIR is required (the folder that holds sequences/)");
    if (out.empty()) throw ConfigError("--out DIR is required");
    if (!baseline.empty() && baseline != "scancontext")
      throw ConfigError("--baseline '" + baseline + "' is unknown; the one available is: scancontext");
    if (cfg.descriptor == "cnn" && model.empty()) throw ConfigError("descriptor cnn needs --model model.pt");
    const fs::path outdir(out);
    fs::create_directories(outdir);

    std::unique_ptr<localization::SegmentDescriber> describer =
        cfg.descriptor == "cnn" ? localization::make_cnn_describer(model, cfg.cnn)
                                : localization::make_eigen_describer(cfg.eigen);

    const auto gt_seq = io::KittiSequence::open(root, sequence);
    std::vector<std::size_t> frames;
    for (std::size_t i = 0; i < gt_seq.frames().size(); i += static_cast<std::size_t>(cfg.scan_stride))
      frames.push_back(gt_seq.frames()[i]);
    if (cfg.max_scans > 0 && frames.size() > static_cast<std::size_t>(cfg.max_scans))
      frames.resize(static_cast<std::size_t>(cfg.max_scans));
    if (frames.empty()) throw InputError(gt_seq.sequence_dir().string() + ": no scans");
    const bool have_gt = gt_seq.has_poses();

    std::string odom_file = odometry;
    if (odom_file.empty() && cfg.mode == "online") {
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
    const Pose Tr = gt_seq.calibration().Tr;

    std::vector<Timing> timings;
    std::ostringstream summary;
    summary << "sequence: " << sequence << "\nmode: " << cfg.mode << "\ndescriptor: " << describer->name() << "\n";
    std::ostringstream csv;
    const auto wall0 = Clock::now();

    if (robots > 1) {
      if (!have_gt) throw InputError("--robots needs ground-truth poses (poses/" + sequence + ".txt)");
      const std::size_t n_r = static_cast<std::size_t>(robots);
      const std::size_t per = frames.size() / n_r;
      if (per < 10) throw ConfigError("--robots " + std::to_string(robots) + " leaves fewer than 10 scans per robot");
      std::vector<std::unique_ptr<localization::Localizer>> locs;
      for (std::size_t r = 0; r < n_r; ++r)
        locs.push_back(std::make_unique<localization::Localizer>(cfg.localizer, cfg.segmentation, *describer,
                                                                 static_cast<std::uint16_t>(r), false));
      recognition::SegmentMap map(describer->dim(), cfg.map);
      csv << "query_frame,robot,localized,x,y,z,qx,qy,qz,qw,inliers,error_m,rotation_error_deg\n";
      std::vector<double> errs;
      std::size_t associations = 0, cloud_bytes = 0, segment_bytes = 0, descriptor_bytes = 0;
      std::vector<std::size_t> robot_assoc(n_r, 0);
      app::Progress prog("robots", per, "steps");
      const double t_begin = gt_seq.time(frames[0]);
      double t_span = 0;
      for (std::size_t step = 0; step < per; ++step) {
        // The robots segment and describe their scans in parallel (one thread each) ...
        std::vector<io::Scan> scans(n_r);
        std::vector<Timing> tms(n_r);
        std::vector<std::thread> threads;
        for (std::size_t r = 0; r < n_r; ++r)
          threads.emplace_back([&, r] {
            const std::size_t f = frames[r * per + step];
            scans[r] = gt_seq.read_scan(f);
            locs[r]->process(scans[r].points, scans[r].labels, gt_seq.pose_velo(f), gt_seq.time(f), f);
            tms[r].t = locs[r]->timings();
          });
        for (auto& t : threads) t.join();
        // ... then the central thread updates the map and localizes each robot against it.
        for (std::size_t r = 0; r < n_r; ++r) {
          const std::size_t f = frames[r * per + step];
          auto t0 = Clock::now();
          for (auto& d : locs[r]->take_completed()) map.insert(std::move(d.segment), d.descriptor);
          tms[r].map_update_ms = ms_since(t0);
          const auto res = locs[r]->localize(map, gt_seq.time(f), true, /*own_source_only=*/true);
          const auto& lt = locs[r]->timings();
          tms[r].t.retrieval_ms = lt.retrieval_ms;
          tms[r].t.verification_ms = lt.verification_ms;
          tms[r].frame = f;
          cloud_bytes += 12 * scans[r].points.size();
          segment_bytes += 12 * tms[r].t.described_points;
          descriptor_bytes += tms[r].t.described_segments * (static_cast<std::size_t>(describer->dim()) * 4 + 36);
          csv << f << "," << r << "," << (res.accepted ? 1 : 0) << ",";
          if (res.accepted) {
            const Pose gt = gt_seq.pose_velo(f);
            const Pose est = res.T_map_local * gt;
            const double e = (est.translation() - gt.translation()).norm();
            errs.push_back(e);
            ++associations;
            ++robot_assoc[r];
            pose_cols(csv, est);
            csv << "," << res.inliers << "," << e << "," << yaw_deg(est, gt) << "\n";
          } else {
            csv << ",,,,,,," << res.clique_size << ",,\n";
          }
          timings.push_back(tms[r]);
        }
        t_span = gt_seq.time(frames[step]) - t_begin;
        prog.add();
      }
      prog.finish();
      const double secs = std::max(1e-9, t_span);
      std::size_t within3 = 0;
      for (double e : errs) within3 += e < 3.0 ? 1 : 0;
      summary << "associations_within_3m: " << within3 << "\n";
      char buf[1024];
      std::snprintf(buf, sizeof(buf),
                    "robots: %d\nsteps: %zu\nplayback_s: %.1f\nglobal_associations: %zu\nmedian_association_error_m: %.3f\n"
                    "map_segments: %zu\nbandwidth_kB_per_s: {local_clouds: %.1f, segments: %.1f, descriptors: %.1f}\n",
                    robots, per, secs, associations, median(errs), map.size(), cloud_bytes / 1000.0 / secs,
                    segment_bytes / 1000.0 / secs, descriptor_bytes / 1000.0 / secs);
      summary << buf << "associations_per_robot: [";
      for (std::size_t r = 0; r < n_r; ++r) summary << (r ? ", " : "") << robot_assoc[r];
      summary << "]\n";
      if (!map_out.empty()) map.save(map_out);
    } else if (cfg.mode == "map-query") {
      if (!have_gt) throw InputError("map-query needs ground-truth poses (poses/" + sequence + ".txt) for the map");
      const std::size_t n_map = std::min(frames.size(), static_cast<std::size_t>(cfg.map_scans));
      if (n_map == frames.size())
        throw ConfigError("map_scans = " + std::to_string(cfg.map_scans) + " leaves no queries among " +
                          std::to_string(frames.size()) + " scans; lower it (--set map_scans=N)");
      recognition::SegmentMap map(describer->dim(), cfg.map);
      localization::ScanContextDatabase sc(cfg.scan_context);
      const bool with_sc = baseline == "scancontext";
      {
        localization::Localizer mapper(cfg.localizer, cfg.segmentation, *describer, 0, cfg.map.keep_points);
        app::Progress prog("map", n_map, "scans");
        for (std::size_t i = 0; i < n_map; ++i) {
          const std::size_t f = frames[i];
          const io::Scan scan = gt_seq.read_scan(f);
          const Pose T = gt_seq.pose_velo(f);
          mapper.process(scan.points, scan.labels, T, gt_seq.time(f), f);
          for (auto& d : mapper.take_completed()) map.insert(std::move(d.segment), d.descriptor);
          if (with_sc) sc.add(scan.points, T);
          prog.add();
        }
        mapper.flush();
        for (auto& d : mapper.take_completed()) map.insert(std::move(d.segment), d.descriptor);
        prog.finish();
        summary << "rejected_vehicles: " << mapper.rejected_vehicles() << "\n";
      }
      const auto rep = map.size_report();
      summary << "map_scans: " << n_map << "\nmap_segments: " << map.size() << "\nmap_raw_points_kB: "
              << rep.raw_point_bytes / 1000.0 << "\nmap_descriptors_kB: " << rep.descriptor_bytes / 1000.0
              << "\nmap_compression: " << rep.compression() << "\n";
      if (!map_out.empty()) map.save(map_out);

      // Revisit classification: each query's true distance to the nearest map scan's true position,
      // and whether it drives the other way (heading against that scan's).
      PoseList map_poses, query_poses;
      for (std::size_t i = 0; i < frames.size(); ++i)
        (i < n_map ? map_poses : query_poses).push_back(gt_seq.pose_velo(frames[i]));
      const std::vector<localization::QueryRevisit> revisits =
          localization::classify_revisits(map_poses, query_poses, cfg.evaluation);

      // The queries are verified down to the precision-recall curve's lowest threshold; a query is
      // localized at the configured one. The clique and its pose do not depend on the threshold
      // (exact maximum clique), so every point of the curve is what a run at that threshold gives.
      const int min_consistent = cfg.localizer.verification.min_consistent;
      localization::LocalizerConfig query_cfg = cfg.localizer;
      query_cfg.verification.min_consistent = std::min(min_consistent, cfg.evaluation.pr_min_consistent);
      localization::Localizer query(query_cfg, cfg.segmentation, *describer, 1, cfg.map.keep_points);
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
        query.process(scan.points, scan.labels, od, gt_seq.time(f), f);
        const localization::LocalizationResult r = query.localize(map, gt_seq.time(f), false);
        tm.t = query.timings();
        attempts += r.attempted ? 1 : 0;
        seg_out.emplace_back();
        const Pose est = r.T_map_local * od;
        const bool seg_localized = r.accepted && r.clique_size >= static_cast<std::size_t>(min_consistent);
        row(f, "segmap", seg_localized, r.accepted ? &est : nullptr, gt, double(r.clique_size),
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
             localization::clique_thresholds(seg_out, query_cfg.verification.min_consistent));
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
      if (cfg.export_map) cfg.map.keep_points = true;
      localization::LoopCloser closer(cfg.loop_closure, cfg.localizer, cfg.segmentation, cfg.map, cfg.pose_graph,
                                      *describer);
      csv << "query_frame,anchor_frame,inliers,x,y,z,qx,qy,qz,qw,error_m,rotation_error_deg\n";
      std::vector<double> closure_err;
      std::vector<std::size_t> used;
      std::size_t gated = 0;
      app::Progress prog("drive", frames.size(), "scans");
      for (std::size_t f : frames) {
        Timing tm;
        tm.frame = f;
        const auto t0 = Clock::now();
        const io::Scan scan = gt_seq.read_scan(f);
        tm.io_ms = ms_since(t0);
        const localization::LoopCloserReport rep =
            closer.process(scan.points, scan.labels, drive.pose_velo(f), gt_seq.time(f), f);
        used.push_back(f);
        tm.t = rep.timings;
        tm.map_update_ms = rep.map_update_ms;
        tm.pose_graph_ms = rep.pose_graph_ms;
        gated += rep.closure_gated ? 1 : 0;
        if (rep.closure_added) {
          const std::size_t fa = used[rep.anchor_node];
          csv << f << "," << fa << "," << rep.localization.inliers << ",";
          pose_cols(csv, rep.T_anchor_node);
          if (have_gt) {
            const Pose truth = gt_seq.pose_velo(fa).inverse() * gt_seq.pose_velo(f);
            const double e = (truth.inverse() * rep.T_anchor_node).translation().norm();
            closure_err.push_back(e);
            csv << "," << e << "," << yaw_deg(truth, rep.T_anchor_node) << "\n";
          } else {
            csv << ",,\n";
          }
        }
        timings.push_back(tm);
        prog.add();
      }
      prog.finish();
      closer.finish();
      const PoseList est = closer.poses();
      PoseList est_cam, od_cam, gt_list;
      for (std::size_t i = 0; i < used.size(); ++i) {
        est_cam.push_back(io::cam0_pose_from_velo(est[i], Tr));
        od_cam.push_back(io::cam0_pose_from_velo(closer.odometry()[i], Tr));
      }
      io::write_poses_file(outdir / "poses_optimized.txt", est_cam);
      io::write_poses_file(outdir / "poses_odometry.txt", od_cam);
      summary << "scans: " << used.size() << "\nloop_closures: " << closer.graph().num_loop_closures()
              << "\nloop_closures_rejected: " << closer.graph().num_rejected_closures()
              << "\nloop_closures_gated: " << gated
              << "\nclosure_median_error_m: " << median(closure_err) << "\nmap_segments: " << closer.map().size()
              << "\n";
      if (have_gt) {
        PoseList gt_cam;
        for (std::size_t f : used) {
          gt_list.push_back(gt_seq.pose_velo(f));
          gt_cam.push_back(gt_seq.pose_cam0(f));
        }
        io::write_poses_file(outdir / "poses_ground_truth.txt", gt_cam);
        {  // How much the drive revisits, and how wrong the accepted closures are.
          std::vector<Eigen::Vector3d> pos;
          std::vector<double> times;
          for (std::size_t i = 0; i < used.size(); ++i) {
            pos.push_back(gt_list[i].translation());
            times.push_back(gt_seq.time(used[i]));
          }
          const auto rv = localization::online_revisits(pos, times, cfg.evaluation.revisit_radius_m,
                                                        cfg.localizer.time_filter_s);
          std::size_t wrong = 0;
          double worst = 0;
          for (double e : closure_err) wrong += e > cfg.evaluation.correct_within_m, worst = std::max(worst, e);
          char rb[384];
          std::snprintf(rb, sizeof(rb),
                        "revisit_scans: %zu\nrevisit_definition: {radius_m: %g, older_than_s: %g}\n"
                        "closures_wrong: {beyond_m: %g, count: %zu, max_error_m: %.3f}\n",
                        std::size_t(std::count(rv.begin(), rv.end(), std::uint8_t{1})), cfg.evaluation.revisit_radius_m,
                        cfg.localizer.time_filter_s, cfg.evaluation.correct_within_m, wrong, worst);
          summary << rb;
        }
        const double d_od = (closer.odometry().back().translation() - gt_list.back().translation()).norm();
        const double d_pg = (est.back().translation() - gt_list.back().translation()).norm();
        const auto pe_od = localization::position_errors(gt_list, closer.odometry());
        const auto pe_pg = localization::position_errors(gt_list, est);
        char buf[512];
        std::snprintf(buf, sizeof(buf),
                      "end_point_drift_m: {odometry: %.3f, with_loop_closures: %.3f}\n"
                      "mean_position_error_m: {odometry: %.3f, with_loop_closures: %.3f}\n",
                      d_od, d_pg, std::accumulate(pe_od.begin(), pe_od.end(), 0.0) / double(pe_od.size()),
                      std::accumulate(pe_pg.begin(), pe_pg.end(), 0.0) / double(pe_pg.size()));
        summary << buf;
        summary << errors_yaml("kitti_errors_odometry", localization::kitti_errors(gt_list, closer.odometry()));
        summary << errors_yaml("kitti_errors_with_loop_closures", localization::kitti_errors(gt_list, est));
      }
      if (!map_out.empty()) closer.map().save(map_out);
      if (cfg.export_map) summary << app::export_corrected_map(closer, used, est, *describer, cfg.reconstruction_threshold,
                                              static_cast<std::size_t>(cfg.mesh_max_triangles), outdir);
    }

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
