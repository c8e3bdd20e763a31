// segmap-odometry: LiDAR odometry of a KITTI-format sequence from its scans alone (odometry/lidar_odometry.hpp).
// Writes the trajectory as a KITTI poses file and, where ground truth exists, the KITTI devkit's errors
// and plots.

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <numeric>
#include <sstream>

#include "segmap/app/cli.hpp"
#include "segmap/app/progress.hpp"
#include "segmap/common/pose_math.hpp"
#include "segmap/common/statistics.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/app/scan_source.hpp"
#include "segmap/io/kitti.hpp"
#include "segmap/localization/trajectory_errors.hpp"
#include "segmap/odometry/lidar_odometry.hpp"

using namespace segmap;
namespace fs = std::filesystem;

namespace {

struct OdometryRunConfig {
  odometry::LidarOdometryConfig odometry;
  io::KittiReaderConfig reader;
  int max_scans = 0;

  template <class V>
  void visit(V& v) {
    v.section("odometry", odometry, "LiDAR odometry (docs/odometry.md).");
    v.section("reader", reader, "KITTI reader.");
    v.field("max_scans", max_scans, "Stop after this many scans (0: all).", {0, 100000000});
  }
};

/// The devkit's errors; null when the drive is too short for one of its 100-800 m segments (a figure that
/// was not measured is not a zero).
std::string errors_yaml(const char* name, const localization::KittiErrors& e) {
  if (e.segments == 0) return std::string(name) + ": {translation_percent: null, rotation_deg_per_m: null, segments: 0}\n";
  char buf[256];
  std::snprintf(buf, sizeof(buf), "%s: {translation_percent: %.4f, rotation_deg_per_m: %.6f, segments: %zu}\n", name,
                e.translation_percent, e.rotation_deg_per_m, e.segments);
  return buf;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App cli{"LiDAR odometry of a drive (KITTI sequence, scan folder or bag) from its scans alone: scan-to-map ICP against a local "
               "voxel map (KISS-ICP's recipe). Writes the trajectory as a KITTI poses file and, with ground truth, "
               "the KITTI devkit's errors and plots.",
               "segmap-odometry"};
  app::CommonOptions common;
  app::ScanSourceOptions source;
  std::string out, plot_script =
#ifdef SEGMAP_SOURCE_DIR
      std::string(SEGMAP_SOURCE_DIR) + "/experiments/odometry_plots.py";
#else
      "";
#endif
  bool no_plots = false;
  std::string evaluate;
  app::add_common_options(cli, common);
  app::add_scan_source_options(cli, source,
                               "KITTI dataset folder (holds sequences/, and poses/ for the errors; a drive's own poses "
                               "from --trajectory or a bag's --odometry-topic are the ground truth likewise)");
  cli.add_option("--out", out, "Output folder; required")
      ->check(segmap::app::output_check(segmap::io::OutputKind::Folder));
  app::add_shorthand(cli, common, "--max-scans", "max_scans", "Stop after this many scans (0: all)");
  cli.add_option("--plot-script", plot_script, "Plotting script")->capture_default_str();
  cli.add_flag("--no-plots", no_plots, "Write only the text and CSV outputs");
  cli.add_option("--evaluate", evaluate,
                 "Run no odometry: evaluate this KITTI poses file (another odometry's, or the simulator's odometry/XX.txt) "
                 "against the ground truth, as the odometry's own results are (summary.yaml, errors_by_length.csv)");

  return app::run(cli, argc, argv, [&] {
    app::set_verbose(common.verbose);
    OdometryRunConfig cfg;
    if (app::load_or_print(common, cfg)) return 0;
    if (out.empty()) throw ConfigError("--out DIR is required");
    const auto seq = app::open_scan_source(source, cfg.reader);
    std::vector<std::size_t> frames = seq.frames();
    if (cfg.max_scans > 0 && frames.size() > static_cast<std::size_t>(cfg.max_scans))
      frames.resize(static_cast<std::size_t>(cfg.max_scans));
    if (frames.empty()) throw InputError(seq.sequence_dir().string() + ": no scans");
    for (std::size_t i = 1; i < frames.size(); ++i)  // before any work: the odometry needs increasing times
      if (!(seq.time(frames[i]) > seq.time(frames[i - 1])))
        throw InputError(seq.times_path().string() + ": the time of frame " +
                         std::to_string(frames[i]) + " (" + std::to_string(seq.time(frames[i])) +
                         " s) does not follow frame " + std::to_string(frames[i - 1]) + "'s (" +
                         std::to_string(seq.time(frames[i - 1])) + " s): times must increase");
    const fs::path outdir(out);
    io::require_writable_dir(outdir);
    if (!evaluate.empty()) {
      if (!seq.has_poses()) throw InputError(seq.poses_path().string() + ": no ground truth to evaluate against");
      const PoseList cam = io::read_poses(evaluate);
      PoseList gt, est;
      for (std::size_t f : frames) {
        if (f >= cam.size())
          throw InputError(evaluate + ": " + std::to_string(cam.size()) + " poses, but the sequence has frame " +
                           std::to_string(f));
        gt.push_back(seq.pose_velo(f));
        est.push_back(io::velo_pose_from_cam0(cam[f], seq.calibration().Tr));
      }
      const Pose align = gt.front() * est.front().inverse();  // the same first pose
      for (Pose& p : est) p = align * p;
      const auto pe = localization::position_errors(gt, est);
      const auto ke = localization::kitti_errors(gt, est);
      std::ostringstream summary;
      char buf[256];
      std::snprintf(buf, sizeof(buf), "evaluated: %s\nscans: %zu\nend_point_drift_m: %.4f\nmean_position_error_m: %.4f\n",
                    evaluate.c_str(), frames.size(), pe.back(),
                    std::accumulate(pe.begin(), pe.end(), 0.0) / double(pe.size()));
      summary << buf << errors_yaml("kitti_errors", ke);
      io::write_file_atomic(outdir / "summary.yaml", summary.str());
      std::fputs(summary.str().c_str(), stdout);
      return 0;
    }

    // The first pose is the ground truth's where there is one (so that errors need no alignment), else identity.
    const bool have_gt = seq.has_poses();
    const Pose start = have_gt ? seq.pose_velo(frames.front()) : Pose::Identity();
    // De-skewing where the scans need it (the reader's rule, reader.motion_compensated) and odometry.deskew allows.
    odometry::LidarOdometryConfig ocfg = cfg.odometry;
    ocfg.deskew = ocfg.deskew && seq.needs_deskew();
    odometry::LidarOdometry odo(ocfg, start);

    std::ostringstream csv;
    csv << "frame,time_s,status,iterations,input_points,source_points,correspondences,threshold_m,condition,"
           "deskew_ms,downsample_ms,icp_ms,map_ms,total_ms,map_voxels,map_points,map_bytes";
    if (have_gt) csv << ",step_translation_error_m,step_rotation_error_deg,position_error_m";
    csv << "\n";
    std::vector<double> total_ms, step_t, step_r;
    std::size_t map_bytes_max = 0, map_voxels_max = 0, map_voxels_at_60s = 0;
    const double t_first = seq.time(frames.front());
    app::Progress prog("odometry", frames.size(), "scans");
    const auto wall0 = std::chrono::steady_clock::now();
    for (std::size_t i = 0; i < frames.size(); ++i) {
      const std::size_t f = frames[i];
      const io::Scan scan = seq.read_scan(f, false);
      const odometry::OdometryResult r = odo.process(scan.points, seq.time(f));
      const auto& m = odo.map();
      map_bytes_max = std::max(map_bytes_max, m.memory_bytes());
      map_voxels_max = std::max(map_voxels_max, m.num_voxels());
      if (seq.time(f) - t_first <= 60.0) map_voxels_at_60s = m.num_voxels();
      total_ms.push_back(r.total_ms());
      char buf[512];
      std::snprintf(buf, sizeof(buf), "%zu,%.6f,%s,%d,%zu,%zu,%zu,%.5f,%.5g,%.3f,%.3f,%.3f,%.3f,%.3f,%zu,%zu,%zu", f,
                    seq.time(f), odometry::odometry_status_name(r.status), r.iterations, r.input_points,
                    r.source_points, r.correspondences, r.threshold_m, r.condition, r.deskew_ms, r.downsample_ms,
                    r.icp_ms, r.map_ms, r.total_ms(), m.num_voxels(), m.num_points(), m.memory_bytes());
      csv << buf;
      if (have_gt) {
        double et = 0, er = 0;
        if (i > 0) {
          const Pose dg = seq.pose_velo(frames[i - 1]).inverse() * seq.pose_velo(f);
          const Pose de = odo.poses()[i - 1].inverse() * r.pose;
          et = (dg.translation() - de.translation()).norm();
          er = rotation_angle_deg(dg, de);
          step_t.push_back(et);
          step_r.push_back(er);
        }
        std::snprintf(buf, sizeof(buf), ",%.5f,%.5f,%.4f", et, er,
                      (r.pose.translation() - seq.pose_velo(f).translation()).norm());
        csv << buf;
      }
      csv << "\n";
      prog.add();
    }
    prog.finish();
    const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();

    const Pose Tr = seq.calibration().Tr;
    PoseList est_cam;
    for (const Pose& p : odo.poses()) est_cam.push_back(io::cam0_pose_from_velo(p, Tr));
    std::ostringstream summary;
    summary << "sequence: " << seq.sequence() << "\nscans: " << frames.size() << "\ndeskew: " << (ocfg.deskew ? "true" : "false")
            << "\nmetric: " << ocfg.metric << "\n" << odo.stats().yaml();
    char buf[512];
    std::snprintf(buf, sizeof(buf),
                  "speed: {scans_per_s: %.2f, median_ms: %.3f, wall_s: %.2f}\n"
                  "map_memory: {voxels_after_first_minute: %zu, voxels_max: %zu, voxels_final: %zu, bytes_max: %zu}\n",
                  double(frames.size()) / wall_s, median(total_ms), wall_s, map_voxels_at_60s, map_voxels_max,
                  odo.map().num_voxels(), map_bytes_max);
    summary << buf;
    if (have_gt) {
      PoseList gt;
      for (std::size_t f : frames) gt.push_back(seq.pose_velo(f));
      const auto pe = localization::position_errors(gt, odo.poses());
      std::snprintf(buf, sizeof(buf),
                    "end_point_drift_m: %.4f\nmean_position_error_m: %.4f\n"
                    "step_errors: {median_m: %.4f, max_m: %.4f, median_deg: %.5f, max_deg: %.5f}\n",
                    pe.back(), std::accumulate(pe.begin(), pe.end(), 0.0) / double(pe.size()), median(step_t),
                    step_t.empty() ? 0.0 : *std::max_element(step_t.begin(), step_t.end()), median(step_r),
                    step_r.empty() ? 0.0 : *std::max_element(step_r.begin(), step_r.end()));
      summary << buf;
      const auto ke = localization::kitti_errors(gt, odo.poses());
      summary << errors_yaml("kitti_errors", ke);
      std::ostringstream ecsv;
      ecsv << "length_m,segments,translation_percent,rotation_deg_per_m\n";
      for (std::size_t k = 0; k < ke.lengths_m.size(); ++k)
        ecsv << ke.lengths_m[k] << "," << ke.segments_by_length[k] << "," << ke.translation_percent_by_length[k]
             << "," << ke.rotation_deg_per_m_by_length[k] << "\n";
      io::write_file_atomic(outdir / "errors_by_length.csv", ecsv.str());
      PoseList gt_cam;
      for (std::size_t f : frames) gt_cam.push_back(seq.pose_cam0(f));
      io::write_poses_file(outdir / "poses_ground_truth.txt", gt_cam);
    }
    const io::ScanProblems problems = seq.scan_problems();
    for (const std::string& msg : problems.messages()) app::warn(msg);
    summary << problems.yaml();
    const odometry::OdometryStats& st = odo.stats();
    if (st.too_few_points + st.not_converged + st.degenerate > 0)
      app::warn(std::to_string(st.too_few_points) + " scans with too few points, " + std::to_string(st.not_converged) +
                " registrations that did not converge and " + std::to_string(st.degenerate) +
                " degenerate ones coasted on the prediction (odometry.csv, column status)");
    io::write_poses_file(outdir / (seq.sequence() + ".txt"), est_cam);
    io::write_file_atomic(outdir / "odometry.csv", csv.str());
    io::write_file_atomic(outdir / "summary.yaml", summary.str());
    std::fputs(summary.str().c_str(), stdout);
    if (!no_plots && !plot_script.empty()) app::run_python_script(plot_script, {outdir.string()});
    return 0;
  });
}
