// segmap-localize --mode online: the drive through one SegMapSystem (loop closure with the pose graph),
// its closures, trajectories, errors, saved map and exported map. The app parses and writes; this
// runs the loop and computes the summary.

#include "localize_online.hpp"

#include <algorithm>
#include <cstdio>
#include <numeric>
#include <optional>

#include "segmap/app/progress.hpp"
#include "segmap/common/statistics.hpp"
#include "segmap/common/timing.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/localization/map_file.hpp"
#include "segmap/localization/query_evaluation.hpp"
#include "segmap/localization/trajectory_errors.hpp"
#include "localize_csv.hpp"
#include "localize_map_export.hpp"

namespace segmap::app {

namespace {
std::string errors_yaml(const char* name, const localization::KittiErrors& e) {
  char buf[256];
  std::snprintf(buf, sizeof(buf), "%s: {translation_percent: %.3f, rotation_deg_per_m: %.5f, segments: %zu}\n", name,
                e.translation_percent, e.rotation_deg_per_m, e.segments);
  return buf;
}
}  // namespace

std::string run_online(const io::KittiSequence& gt_seq, DriveOdometry& drive_odometry,
                       const std::vector<std::size_t>& frames, localization::SegMapSystemConfig system_config,
                       description::SegmentDescriber& describer, const OnlineRunOptions& opt,
                       const std::filesystem::path& outdir, std::ostringstream& csv, std::vector<Timing>& timings) {
  const bool have_gt = gt_seq.has_poses();
  const Pose Tr = gt_seq.calibration().Tr;
  std::ostringstream summary;
  if (opt.export_map) system_config.map.keep_points = true;
  localization::SegMapSystem system(system_config, describer);
  csv << "query_frame,anchor_frame,inliers,x,y,z,qx,qy,qz,qw,error_m,rotation_error_deg\n";
  std::vector<double> closure_err;
  output::ViewerScene viewer;  // the closures now; the map, trajectories and ends after finish()
  std::vector<std::size_t> used;
  std::size_t gated = 0;
  app::Progress prog("drive", frames.size(), "scans");
  for (std::size_t f : frames) {
    Timing tm;
    tm.frame = f;
    const auto t0 = Clock::now();
    io::Scan scan = gt_seq.read_scan(f);
    tm.io_ms = ms_since(t0);
    const Pose T_odom = drive_odometry.next(f, gt_seq.time(f), scan.points, tm.odometry_ms);
    const std::optional<Pose> truth = have_gt ? std::optional<Pose>(gt_seq.pose_velo(f)) : std::nullopt;
    const localization::ScanReport rep =
        system.process({&scan.points, &scan.labels, T_odom, gt_seq.time(f), f, truth});
    used.push_back(f);
    tm.t = rep.timings;
    tm.map_update_ms = rep.map_update_ms;
    tm.pose_graph_ms = rep.pose_graph_ms;
    gated += rep.closure.gated ? 1 : 0;
    if (rep.closure.added) {
      csv << f << "," << rep.anchor_frame << "," << rep.localization.inliers << ",";
      pose_cols(csv, rep.closure.T_anchor_node);
      output::ViewerClosure& vc = viewer.closures.emplace_back();
      vc.scan = used.size() - 1, vc.query_frame = f, vc.anchor_frame = rep.anchor_frame;
      vc.error_m = rep.has_error ? rep.error_m : -1.0, vc.inliers = rep.localization.inliers;
      if (rep.has_error) {
        closure_err.push_back(rep.error_m);
        csv << "," << rep.error_m << "," << rep.rotation_error_deg << "\n";
      } else {
        csv << ",,\n";
      }
    }
    timings.push_back(tm);
    prog.add();
  }
  prog.finish();
  system.finish();
  const PoseList est = system.poses();
  PoseList est_cam, od_cam, gt_list;
  for (std::size_t i = 0; i < used.size(); ++i) {
    est_cam.push_back(io::cam0_pose_from_velo(est[i], Tr));
    od_cam.push_back(io::cam0_pose_from_velo(system.odometry()[i], Tr));
  }
  io::write_poses_file(outdir / "poses_optimized.txt", est_cam);
  io::write_poses_file(outdir / "poses_odometry.txt", od_cam);
  summary << drive_odometry.yaml();
  summary << "scans: " << used.size() << "\nloop_closures: " << system.loop_closer().graph().num_loop_closures()
          << "\nloop_closures_rejected: " << system.loop_closer().graph().num_rejected_closures()
          << "\nloop_closures_gated: " << gated
          << "\nclosure_median_error_m: " << median(closure_err) << "\nmap_segments: " << system.map().size()
          << "\n" << verification_yaml(system.verification_stats());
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
      const auto rv = localization::online_revisits(pos, times, opt.revisit_radius_m,
                                                    system_config.localizer.time_filter_s);
      std::size_t wrong = 0;
      double worst = 0;
      for (double e : closure_err) wrong += e > opt.correct_within_m, worst = std::max(worst, e);
      char rb[384];
      std::snprintf(rb, sizeof(rb),
                    "revisit_scans: %zu\nrevisit_definition: {radius_m: %g, older_than_s: %g}\n"
                    "closures_wrong: {beyond_m: %g, count: %zu, max_error_m: %.3f}\n",
                    std::size_t(std::count(rv.begin(), rv.end(), std::uint8_t{1})), opt.revisit_radius_m,
                    system_config.localizer.time_filter_s, opt.correct_within_m, wrong, worst);
      summary << rb;
    }
    const double d_od = (system.odometry().back().translation() - gt_list.back().translation()).norm();
    const double d_pg = (est.back().translation() - gt_list.back().translation()).norm();
    const auto pe_od = localization::position_errors(gt_list, system.odometry());
    const auto pe_pg = localization::position_errors(gt_list, est);
    char buf[512];
    std::snprintf(buf, sizeof(buf),
                  "end_point_drift_m: {odometry: %.3f, with_loop_closures: %.3f}\n"
                  "mean_position_error_m: {odometry: %.3f, with_loop_closures: %.3f}\n",
                  d_od, d_pg, std::accumulate(pe_od.begin(), pe_od.end(), 0.0) / double(pe_od.size()),
                  std::accumulate(pe_pg.begin(), pe_pg.end(), 0.0) / double(pe_pg.size()));
    summary << buf;
    summary << errors_yaml("kitti_errors_odometry", localization::kitti_errors(gt_list, system.odometry()));
    summary << errors_yaml("kitti_errors_with_loop_closures", localization::kitti_errors(gt_list, est));
  }
  if (!opt.map_out.empty())
    localization::save_map_file(opt.map_out, system.map(), describer.signature(), est, opt.map_points, opt.producer);
  const bool want_viewer = opt.viewer.enabled;
  if (opt.export_map)
    summary << map_export_yaml(output::export_corrected_map(system, used, describer, opt.reconstruction_threshold,
                                                            opt.mesh_max_triangles, outdir, want_viewer ? &viewer : nullptr),
                               system.map());
  if (want_viewer)
    summary << write_online_viewer(std::move(viewer), system, used, gt_list, opt.viewer, opt.correct_within_m,
                                   opt.export_map, opt.producer, outdir);
  summary << descriptor_storage_yaml(system.map());
  return summary.str();
}

}  // namespace segmap::app
