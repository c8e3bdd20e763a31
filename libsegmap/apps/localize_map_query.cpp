// segmap-localize --mode map-query: the map of the first map_scans scans (or a saved map, or one
// segmented from a prior dense cloud), the queries against it with the optional Scan Context
// baseline, their evaluation and the precision-recall curve. The app parses and writes; this runs the
// queries and computes the summary.

#include "localize_map_query.hpp"

#include <algorithm>
#include <cstdio>
#include <optional>

#include "segmap/app/cli.hpp"
#include "segmap/app/progress.hpp"
#include "segmap/common/error.hpp"
#include "segmap/common/timing.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/io/point_cloud_file.hpp"
#include "segmap/localization/map_file.hpp"
#include "segmap/localization/map_tools.hpp"
#include "localize_csv.hpp"

namespace segmap::app {

std::string run_map_query(const io::KittiSequence& gt_seq, const io::KittiSequence& drive,
                          const std::vector<std::size_t>& frames,
                          const localization::SegMapSystemConfig& system_config,
                          description::SegmentDescriber& describer, const MapQueryRunOptions& opt,
                          const std::filesystem::path& outdir, std::ostringstream& csv,
                          std::vector<Timing>& timings) {
  std::ostringstream summary;
  std::optional<localization::MapFile> saved;
  std::string cloud_summary;
  if (!opt.map_cloud.empty()) {
    // A prior dense cloud: segmented into a map-query map with no map scans (map_cloud.hpp).
    const auto t0 = Clock::now();
    io::PointCloudFile file = io::read_point_cloud_file(opt.map_cloud, opt.map_cloud_config.drop_non_finite);
    if (file.non_finite > 0)
      app::warn(opt.map_cloud + ": dropped " + std::to_string(file.non_finite) +
                " points with a non-finite coordinate (map_cloud.drop_non_finite)");
    localization::MapCloudReport mc;
    saved.emplace();
    saved->descriptor = describer.signature();
    saved->map = localization::segment_map_cloud(file.points, opt.map_cloud_config, system_config.segmentation,
                                                 system_config.localizer, describer, system_config.map, &mc);
    if (saved->map.size() == 0)
      throw InputError(opt.map_cloud + ": segmenting the cloud (" + std::to_string(mc.points) +
                       " points) gave no segment; check the segmentation settings and the cloud's units");
    saved->scan_poses = mc.virtual_poses;  // the tiles' virtual scans (--save-map stores them)
    std::ostringstream cs;
    cs << "map_cloud: " << opt.map_cloud << "\nmap_cloud_format: " << file.format << "\nmap_cloud_points: " << mc.points
       << "\nmap_cloud_non_finite_points: " << file.non_finite << "\nmap_cloud_tiles: " << mc.tiles_segmented
       << "\nmap_cloud_segments_completed: " << mc.segments_completed
       << "\nmap_cloud_segments_owned: " << mc.segments_owned << "\nmap_cloud_segments: " << saved->map.size()
       << "\nmap_cloud_rejected_vehicles: " << mc.rejected_vehicles << "\nmap_cloud_s: " << ms_since(t0) / 1000.0
       << "\nmap_cloud_revisits: every query (no map scans; the prior is taken to cover the drive)\n";
    cloud_summary = cs.str();
    if (!opt.baseline.empty()) throw ConfigError("--baseline needs the map's scans; it does not run with --map-cloud");
  } else if (!opt.map_in.empty()) {
    saved = localization::load_map_file(opt.map_in, system_config.map);
    localization::check_map_descriptor(opt.map_in, saved->descriptor, describer.signature());
    if (saved->scan_poses.empty())
      throw InputError(opt.map_in + ": the map file holds no scan poses; map-query evaluates revisits against them");
    if (!opt.baseline.empty() && opt.scan_context_in.empty())
      throw ConfigError("--baseline needs the map's scans; with --map give their databases (--scan-context FILE)");
  }
  if (!opt.scan_context_in.empty() && (opt.map_in.empty() || opt.baseline != "scancontext"))
    throw ConfigError("--scan-context FILE goes with --map and --baseline scancontext (the map's scans are not read)");
  if (!gt_seq.has_poses())
    throw InputError("map-query needs ground-truth poses (poses/" + gt_seq.sequence() + ".txt) " +
                     (saved ? "to evaluate the queries" : "for the map"));
  const std::size_t n_map = saved ? 0 : std::min(frames.size(), static_cast<std::size_t>(system_config.map_scans));
  if (!saved && n_map == 0) throw ConfigError("map_scans = 0 builds no map; give a saved map with --map FILE");
  if (n_map == frames.size() && opt.map_out.empty())
    throw ConfigError("map_scans = " + std::to_string(system_config.map_scans) + " leaves no queries among " +
                      std::to_string(frames.size()) + " scans; lower it (--set map_scans=N), or save the map "
                      "(--save-map FILE) to build a map only");
  localization::ScanContextDatabase sc(opt.scan_context);
  const bool with_sc = opt.baseline == "scancontext";
  for (const std::string& spec : opt.scan_context_in) {
    const auto [file, placement] = localization::parse_placed_path(spec);
    localization::append_scan_context_database(file, placement.pose(), sc);
  }
  if (!opt.scan_context_out.empty() && (!with_sc || saved))
    throw ConfigError("--save-scan-context needs --baseline scancontext and a map built from the drive's own map scans");
  // The queries are verified down to the precision-recall curve's lowest threshold; a query is
  // localized at the configured one. The clique and its pose do not depend on the threshold
  // (exact maximum clique), so every point of the curve is what a run at that threshold gives.
  const int min_consistent = system_config.localizer.verification.min_consistent;
  const int verified_down_to = std::min(min_consistent, opt.evaluation.pr_min_consistent);
  localization::SegMapSystemConfig sys_cfg = system_config;
  sys_cfg.map_scans = static_cast<int>(n_map);
  localization::SegMapSystem system(sys_cfg, describer, verified_down_to,
                                    saved ? std::optional<recognition::SegmentMap>(std::move(saved->map))
                                          : std::nullopt);
  {
    app::Progress prog("map", n_map, "scans");
    for (std::size_t i = 0; i < n_map; ++i) {
      const std::size_t f = frames[i];
      // Placed with the true pose: de-skewed with the true motion when the scans need it.
      const io::Scan scan = gt_seq.read_scan_deskewed(f);
      const Pose T = opt.placement * gt_seq.pose_velo(f);
      system.process({&scan.points, &scan.labels, T, gt_seq.time(f), f, T});
      if (with_sc) sc.add(scan.points, T);
      prog.add();
    }
    system.finish_map();
    prog.finish();
    summary << "rejected_vehicles: " << system.rejected_vehicles() << "\n"
            << "scans_deskewed: " << (gt_seq.needs_deskew() ? "true" : "false") << "\n";
  }
  const recognition::SegmentMap& map = system.map();
  const auto rep = map.size_report();
  summary << "map_scans: " << n_map << "\nmap_segments: " << map.size() << "\nmap_raw_points_kB: "
          << rep.raw_point_bytes / 1000.0 << "\nmap_descriptors_kB: " << rep.descriptor_bytes / 1000.0
          << "\nmap_compression: " << rep.compression() << "\nmap_memory_bytes: " << map.memory_bytes()
          << "\nmap_memory_bytes_per_segment: " << double(map.memory_bytes()) / double(std::max<std::size_t>(1, map.size()))
          << "\n" << descriptor_storage_yaml(map);
  // Revisit classification: each query's true distance to the nearest map scan's true position,
  // and whether it drives the other way (heading against that scan's). A saved map brings the
  // poses of its scans.
  PoseList map_poses = saved ? saved->scan_poses : PoseList{}, query_poses;
  for (std::size_t i = 0; i < frames.size(); ++i)
    (i < n_map ? map_poses : query_poses).push_back(opt.placement * gt_seq.pose_velo(frames[i]));
  // A prior cloud has no map scans: every query counts as a revisit (the prior is taken to
  // cover the drive), so the revisit figures equal those over all queries.
  const PoseList revisit_poses = opt.map_cloud.empty() ? map_poses : query_poses;
  if (!cloud_summary.empty()) summary << cloud_summary;
  else if (saved) summary << "map_file: " << opt.map_in << "\nmap_file_scans: " << map_poses.size() << "\n";
  if (!opt.map_out.empty())
    localization::save_map_file(opt.map_out, map, describer.signature(), map_poses, opt.map_points, opt.producer);
  if (!opt.scan_context_out.empty()) localization::save_scan_context_database(opt.scan_context_out, sc);
  if (with_sc && sc.size() == 0) throw ConfigError("--baseline scancontext: the database of map scans is empty");
  const std::vector<localization::QueryRevisit> revisits =
      localization::classify_revisits(revisit_poses, query_poses, opt.evaluation);

  // ICP refines against the matched map scan, read from the drive: not when the map scans are a database.
  const bool with_sc_icp = with_sc && opt.scan_context.icp.enabled && opt.scan_context_in.empty();
  system.record_retrieval(true);
  std::vector<localization::RetrievalHits> retrieval;
  std::vector<std::uint8_t> retrieval_revisit;
  std::ostringstream retrieval_csv;
  retrieval_csv << "query_frame,revisit,segments,with_counterpart";
  for (const std::size_t k : localization::kRetrievalK) retrieval_csv << ",hits_k" << k;
  retrieval_csv << "\n";
  csv << "query_frame,method,localized,x,y,z,qx,qy,qz,qw,inliers,error_m,rotation_error_deg,score,nearest_map_m,"
         "true_x,true_y,true_z,heading_difference_deg,opposite_direction\n";
  std::vector<localization::QueryOutcome> seg_out, sc_out, sci_out;
  std::size_t attempts = 0, n_queries = 0, n_empty = 0, sc_refined = 0;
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
      o.rotation_error_deg = rotation_angle_deg(*est, gt);
      pose_cols(csv, *est);
      csv << "," << inliers << "," << o.error_m << "," << o.rotation_error_deg << tail;
    } else {
      csv << ",,,,,,," << inliers << ",," << tail;
    }
  };
  app::Progress prog("queries", frames.size() - n_map, "scans");
  for (std::size_t i = n_map; i < frames.size(); ++i) {
    const std::size_t f = frames[i];
    const localization::QueryRevisit& revisit = revisits[i - n_map];
    Timing tm;
    tm.frame = f;
    auto t0 = Clock::now();
    // Placed with the drive's pose: de-skewed with the drive's motion when the scans need it.
    const io::Scan scan =
        gt_seq.read_scan_deskewed(f, gt_seq.needs_deskew() ? drive.revolution_motion(f) : Pose::Identity());
    tm.io_ms = ms_since(t0);
    const Pose od = drive.pose_velo(f);
    const Pose gt = opt.placement * gt_seq.pose_velo(f);
    const localization::ScanReport q = system.process({&scan.points, &scan.labels, od, gt_seq.time(f), f, gt});
    const localization::LocalizationResult& r = q.localization;
    if (q.empty_scan) {  // nothing to localize: not a query that can be scored (summary: empty_scan_queries)
      ++n_empty;
      tm.t = q.timings;
      timings.push_back(tm);
      prog.add();
      continue;
    }
    ++n_queries;
    {
      // Retrieval before verification: the query segments placed by the true pose against the map.
      const Pose T_true_odom = gt * od.inverse();
      std::vector<Eigen::Vector3d> placed;
      std::vector<std::vector<std::uint32_t>> slots;
      for (const auto& seg : r.retrieved) {
        placed.push_back(T_true_odom * seg.centroid);
        slots.push_back(seg.map_slots);
      }
      retrieval.push_back(localization::retrieval_hits(placed, slots, map, opt.evaluation.retrieval_counterpart_m));
      retrieval_revisit.push_back(revisit.nearest.distance_m <= opt.evaluation.revisit_radius_m ? 1 : 0);
      retrieval_csv << f << "," << int(retrieval_revisit.back()) << "," << retrieval.back().segments << ","
                    << retrieval.back().with_counterpart;
      for (const std::size_t h : retrieval.back().hits) retrieval_csv << "," << h;
      retrieval_csv << "\n";
    }
    tm.t = q.timings;
    attempts += r.attempted ? 1 : 0;
    seg_out.emplace_back();
    row(f, "segmap", q.localized, r.accepted ? &q.T_world_sensor : nullptr, gt, double(r.clique_size),
        double(r.clique_size), revisit, seg_out.back());
    if (with_sc) {
      t0 = Clock::now();
      const auto m = sc.query(localization::make_scan_context(scan.points, opt.scan_context));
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
          const io::Scan map_scan = gt_seq.read_scan_deskewed(frames[m.map_index], false);
          const auto rf = localization::refine_match_icp(scan.points, map_scan.points, sc.pose(m.map_index),
                                                         m.yaw_rad, opt.scan_context.icp);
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
  const auto& ev = opt.evaluation;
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
                "empty_scan_queries: %zu\nattempted: %zu\n",
                ev.revisit_radius_m, ev.revisit_radius_paper_m, ev.correct_within_m, ev.precise_within_m,
                ev.opposite_heading_deg, n_queries, all.revisit, all.revisit_same, all.revisit_opposite,
                all.revisit_paper, n_empty, attempts);
  summary << buf << verification_yaml(system.verification_stats())
          << localization::retrieval_summary_yaml(retrieval, retrieval_revisit,
                                                  static_cast<std::size_t>(system_config.localizer.knn), min_consistent);
  report("segmap", seg_out, min_consistent, ScoreOrder::kHigherAccepts,
         localization::clique_thresholds(seg_out, verified_down_to));
  if (with_sc) {
    const auto th = localization::distance_thresholds(opt.scan_context.max_distance);
    report("scancontext", sc_out, opt.scan_context.max_distance, ScoreOrder::kLowerAccepts, th);
    if (with_sc_icp) {
      report("scancontext_icp", sci_out, opt.scan_context.max_distance, ScoreOrder::kLowerAccepts, th);
      summary << "scancontext_icp_refined: " << sc_refined << "\n";
    }
  }
  if (non_finite > 0)
    app::warn(std::to_string(non_finite) +
              " accepted estimates have a non-finite position error: counted as non_finite_errors in "
              "summary.yaml, not as localized");
  io::write_file_atomic(outdir / "pr_curve.csv", pr);
  io::write_file_atomic(outdir / "retrieval.csv", retrieval_csv.str());
  return summary.str();
}

}  // namespace segmap::app
