// segmap-localize --robots N: the sequence split into N simultaneous drives (localization::split_drive).
// map-query (the default): localization::CentralMapQuery, the robots localized against one central
// map (ground-truth poses); here its rows, the associations and the bandwidth table. --mode online:
// the robots drive with their odometry through MultiRobotSystem (one joint pose graph, inter-robot
// constraints), and the summary has per-robot and joint trajectory errors.
#include "localize_robots.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <optional>

#include "segmap/common/timing.hpp"
#include "segmap/app/progress.hpp"
#include "segmap/common/error.hpp"
#include "segmap/localization/map_file.hpp"
#include "localize_csv.hpp"

namespace segmap::app {

std::string run_robots(const io::KittiSequence& gt_seq, const std::vector<std::size_t>& frames,
                       const localization::CentralMapQueryConfig& config, description::SegmentDescriber& describer,
                       const std::string& map_out, std::ostringstream& csv, std::vector<Timing>& timings) {
  const auto drives = localization::split_drive(frames, static_cast<std::size_t>(config.robots));
  const std::size_t per = drives[0].size();
  localization::CentralMapQuery query(config, describer);
  csv << "query_frame,robot,localized,x,y,z,qx,qy,qz,qw,inliers,error_m,rotation_error_deg\n";
  std::vector<double> errs;
  app::Progress prog("robots", per, "steps");
  for (std::size_t step = 0; step < per; ++step) {
    const auto records = query.step([&](std::size_t r, localization::CentralQueryScan& s) {
      const std::size_t f = drives[r][step];
      io::Scan scan = gt_seq.read_scan_deskewed(f);  // placed with the true pose
      s.points = std::move(scan.points);
      s.labels = std::move(scan.labels);
      s.T_world_sensor = gt_seq.pose_velo(f);
      s.T_true = s.T_world_sensor;
      s.time = gt_seq.time(f);
      s.frame = f;
    });
    for (const localization::CentralQueryRecord& rec : records) {
      csv << rec.frame << "," << rec.robot << "," << (rec.accepted ? 1 : 0) << ",";
      if (rec.accepted) {
        errs.push_back(rec.error_m);
        pose_cols(csv, rec.T_world_sensor);
        csv << "," << rec.inliers << "," << rec.error_m << "," << rec.rotation_error_deg << "\n";
      } else {
        csv << ",,,,,,," << rec.clique_size << ",,\n";
      }
      Timing tm;
      tm.frame = rec.frame;
      tm.t = rec.timings;
      tm.map_update_ms = rec.map_update_ms;
      timings.push_back(tm);
    }
    prog.add();
  }
  prog.finish();
  const localization::CentralMapQueryCounts n = query.counts();
  const double secs = std::max(1e-9, n.playback_s);
  std::size_t within3 = 0;
  for (double e : errs) within3 += e < 3.0 ? 1 : 0;
  std::ostringstream summary;
  summary << "associations_within_3m: " << within3 << "\n";
  char buf[1024];
  std::snprintf(buf, sizeof(buf),
                "robots: %d\nsteps: %zu\nplayback_s: %.1f\nglobal_associations: %zu\nmedian_association_error_m: %.3f\n"
                "map_segments: %zu\nbandwidth_kB_per_s: {local_clouds: %.1f, segments: %.1f, descriptors: %.1f, "
                "descriptors_int8: %.1f}\n",
                config.robots, n.steps, secs, n.associations, median(errs), n.map_segments,
                n.cloud_bytes / 1000.0 / secs, n.segment_bytes / 1000.0 / secs, n.descriptor_bytes / 1000.0 / secs,
                n.descriptor_int8_bytes / 1000.0 / secs);
  summary << buf << "associations_per_robot: [";
  for (std::size_t r = 0; r < n.robots; ++r) summary << (r ? ", " : "") << n.associations_per_robot[r];
  summary << "]\n";
  summary << verification_yaml(n.verification);
  if (!map_out.empty())
    localization::save_map_file(map_out, query.map(), describer.signature(), {}, false, "segmap-localize --robots");
  return summary.str();
}

std::string run_robots_online(const io::KittiSequence& gt_seq, const OdometryChoice& odometry_choice,
                              const std::vector<std::size_t>& frames, const localization::SegMapSystemConfig& system,
                              description::SegmentDescriber& describer, RobotsOnlineRunOptions opt,
                              const std::filesystem::path& outdir, std::ostringstream& csv,
                              std::vector<Timing>& timings) {
  using localization::ClosureKind;
  const int robots = opt.robots;
  const double wrong_beyond_m = opt.correct_within_m;
  std::optional<localization::MapFile>& prior = opt.prior;
  const std::size_t n_r = static_cast<std::size_t>(robots);
  const std::size_t off = prior ? 1 : 0;  // the system's robot 0 is the prior map
  PoseList prior_scan_poses;
  std::size_t prior_segments = 0;
  if (prior) {
    prior_scan_poses = prior->scan_poses;
    prior_segments = prior->map.size();
  }
  const auto drives = localization::split_drive(frames, n_r);
  const std::size_t per = drives[0].size();
  const bool have_gt = gt_seq.has_poses();
  localization::MultiRobotSystem sys(system, opt.inter, n_r, describer,
                                     prior ? std::optional<recognition::SegmentMap>(std::move(prior->map)) : std::nullopt);
  // Each robot's odometry in its own frame: robot r > 0 starts at the identity, so that no robot
  // knows where another's frame is (the odometry file's frame is the first robot's; the LiDAR
  // odometry of the first robot starts at the ground truth's first pose, when there is one).
  std::vector<DriveOdometry> robot_odometry;
  for (std::size_t r = 0; r < n_r; ++r)
    robot_odometry.push_back(odometry_choice.make(
        r == 0 || !odometry_choice.file ? Pose::Identity() : odometry_choice.file->pose_velo(drives[r].front()).inverse(),
        r == 0 && have_gt ? gt_seq.pose_velo(frames.front()) : Pose::Identity()));
  std::vector<PoseList> truth(n_r);
  std::size_t intra_gated = 0, inter_gated = 0, linked_scans = 0;
  // Bandwidth, as map-query's table: descriptors described (new, grown, completed) at 4 bytes a value + 36, and
  // the completed segments that entered the map (what segmap_node sends on ~segments_out, docs/ros.md).
  std::size_t described = 0, inserted = 0;
  app::Progress prog("robots", per, "steps");
  for (std::size_t step = 0; step < per; ++step) {
    for (std::size_t r = 0; r < n_r; ++r) {
      const std::size_t f = drives[r][step];
      Timing tm;
      tm.frame = f;
      const auto t0 = Clock::now();
      io::Scan scan = gt_seq.read_scan(f);
      tm.io_ms = ms_since(t0);
      const Pose T_odom = robot_odometry[r].next(f, gt_seq.time(f), scan.points, tm.odometry_ms);
      std::optional<Pose> T_true;
      if (have_gt) {
        T_true = gt_seq.pose_velo(f);
        truth[r].push_back(*T_true);
      }
      const auto rep =
          sys.process(r + off, {&scan.points, &scan.labels, T_odom, gt_seq.time(f), f, T_true});
      intra_gated += rep.intra_gated ? 1 : 0;
      inter_gated += rep.inter_gated;
      linked_scans += rep.linked ? 1 : 0;
      described += rep.timings.described_segments;
      inserted += rep.segments_inserted;
      tm.t = rep.timings;
      tm.pose_graph_ms = rep.pose_graph_ms;
      timings.push_back(tm);
    }
    prog.add();
  }
  prog.finish();
  sys.finish();

  csv << "query_frame,robot,anchor_frame,anchor_robot,kind,inliers,x,y,z,qx,qy,qz,qw,error_m,rotation_error_deg\n";
  std::size_t n_intra = 0, n_inter = 0, n_prior = 0, wrong_intra = 0, wrong_inter = 0, wrong_prior = 0;
  double worst = 0;
  std::vector<double> err_intra, err_inter, err_prior;
  for (const auto& c : sys.closures()) {
    const bool is_inter = c.kind == ClosureKind::kInter;
    const bool is_prior = is_inter && off == 1 && c.robot_a == 0;
    (is_prior ? n_prior : is_inter ? n_inter : n_intra) += 1;
    // Drives are numbered 0.. in the CSV; the prior map's anchor is "map".
    csv << c.frame_b << "," << c.robot_b - off << ",";
    if (is_prior) csv << ",map,prior,";
    else csv << c.frame_a << "," << c.robot_a - off << "," << (is_inter ? "inter" : "intra") << ",";
    csv << c.consistent << ",";
    pose_cols(csv, c.T_ab);
    if (c.has_error) {
      char b[64];
      std::snprintf(b, sizeof(b), ",%.4f,%.3f\n", c.error_m, c.rotation_error_deg);
      csv << b;
      (is_prior ? err_prior : is_inter ? err_inter : err_intra).push_back(c.error_m);
      if (c.error_m > wrong_beyond_m) (is_prior ? wrong_prior : is_inter ? wrong_inter : wrong_intra) += 1;
      worst = std::max(worst, c.error_m);
    } else {
      csv << ",,\n";
    }
  }
  const Pose Tr = gt_seq.calibration().Tr;
  for (std::size_t r = 0; r < n_r; ++r) {
    PoseList est_cam, od_cam;
    for (const Pose& p : sys.poses(r + off)) est_cam.push_back(io::cam0_pose_from_velo(p, Tr));
    for (const Pose& p : sys.odometry(r + off)) od_cam.push_back(io::cam0_pose_from_velo(p, Tr));
    io::write_poses_file(outdir / ("poses_optimized_robot" + std::to_string(r) + ".txt"), est_cam);
    io::write_poses_file(outdir / ("poses_odometry_robot" + std::to_string(r) + ".txt"), od_cam);
  }

  std::ostringstream s;
  for (std::size_t r = 0; r < n_r; ++r) {  // "odometry_source: ..." per robot, as robot_R_...
    std::istringstream lines(robot_odometry[r].yaml());
    for (std::string line; std::getline(lines, line);) s << "robot_" << r << "_" << line << "\n";
  }
  s << "robots: " << robots << "\nmulti_robot: joint_pose_graph\nsteps: " << per << "\nscans: " << per * n_r
    << "\nloop_closures_intra: " << n_intra << "\nloop_closures_inter: " << n_inter;
  if (prior) s << "\nprior_map_segments: " << prior_segments << "\nconstraints_against_map: " << n_prior;
  s << "\nloop_closures_rejected: " << sys.graph().num_rejected_closures() << "\nloop_closures_gated: {intra: "
    << intra_gated << ", inter: " << inter_gated << "}\ninter_robot_candidates_unconfirmed: "
    << sys.inter_candidates_pending() << "\nrobot_links: " << linked_scans << (prior ? "\nrobots_linked_to_map: [" : "\nrobots_linked_to_robot_0: [");
  for (std::size_t r = 0; r < n_r; ++r) s << (r ? ", " : "") << (sys.linked(r + off) ? 1 : 0);
  s << "]\nmap_segments: " << sys.map_segments() << "\nmap_segments_per_robot: [";
  for (std::size_t r = 0; r < n_r; ++r) s << (r ? ", " : "") << sys.map(r + off).size();
  s << "]\n" << verification_yaml(sys.verification_stats());
  {
    const double secs = std::max(1e-9, gt_seq.time(drives[0].back()) - gt_seq.time(drives[0].front()));
    const double per_value = 4.0 * describer.dim() + 36.0;
    char bw[512];
    std::snprintf(bw, sizeof(bw),
                  "bandwidth_kB_per_s: {descriptors: %.4f, descriptors_int8: %.4f, map_segments: %.4f}\n"
                  "bandwidth_counts: {playback_s: %.3f, described_segments: %zu, map_segments_inserted: %zu, "
                  "bytes_per_descriptor: %.0f}\n",
                  described * per_value / 1000.0 / secs, described * (describer.dim() + 36.0) / 1000.0 / secs,
                  inserted * per_value / 1000.0 / secs, secs, described, inserted, per_value);
    s << bw;
  }
  if (!opt.map_out.empty()) {
    std::size_t left_out = 0;
    const recognition::SegmentMap joint = sys.joint_map(system.map, &left_out);
    PoseList scan_poses = prior_scan_poses;
    for (const Pose& p : sys.joint_scan_poses()) scan_poses.push_back(p);
    localization::save_map_file(opt.map_out, joint, describer.signature(), scan_poses, opt.map_points,
                                "segmap-localize --robots " + std::to_string(robots) + " --mode online, sequence " +
                                    gt_seq.sequence());
    s << "map_file_saved: {segments: " << joint.size() << ", left_out_unlinked: " << left_out << "}\n";
  }
  if (!have_gt) return s.str();
  // The median of no closures is null, not NaN.
  const auto med = [](const std::vector<double>& v) {
    if (v.empty()) return std::string("null");
    char b[32];
    std::snprintf(b, sizeof(b), "%.3f", median(v));
    return std::string(b);
  };
  char buf[512];
  s << "closure_median_error_m: {intra: " << med(err_intra) << ", inter: " << med(err_inter);
  if (prior) s << ", map: " << med(err_prior);
  s << "}\n";
  std::snprintf(buf, sizeof(buf), "closures_wrong: {beyond_m: %g, intra: %zu, inter: %zu, ", wrong_beyond_m, wrong_intra,
                wrong_inter);
  s << buf;
  if (prior) s << "map: " << wrong_prior << ", ";
  std::snprintf(buf, sizeof(buf), "max_error_m: %.3f}\n", worst);
  s << buf;
  // Errors (localization::drive_position_errors): the graph's estimates in robot 0's frame aligned
  // to the truth at robot 0's start, or the prior map's frame; the odometry at its own true start.
  const std::vector<localization::DrivePositionErrors> errors = localization::drive_position_errors(sys, truth);
  double sum_od = 0, sum_pg = 0;
  std::size_t n_all = 0;
  s << "trajectory_errors_per_robot:\n";
  for (std::size_t r = 0; r < n_r; ++r) {
    const std::vector<double>& e_pg = errors[r].joint_graph;
    const std::vector<double>& e_od = errors[r].odometry;
    const std::vector<double>& e_own = errors[r].joint_graph_at_own_start;
    const double m_own = std::accumulate(e_own.begin(), e_own.end(), 0.0) / double(e_own.size());
    const double m_pg = std::accumulate(e_pg.begin(), e_pg.end(), 0.0) / double(e_pg.size());
    const double m_od = std::accumulate(e_od.begin(), e_od.end(), 0.0) / double(e_od.size());
    sum_pg += std::accumulate(e_pg.begin(), e_pg.end(), 0.0);
    sum_od += std::accumulate(e_od.begin(), e_od.end(), 0.0);
    n_all += e_pg.size();
    std::snprintf(buf, sizeof(buf),
                  "  - {robot: %zu, linked: %d, end_point_drift_m: {odometry: %.3f, joint_graph: %.3f}, "
                  "mean_position_error_m: {odometry: %.3f, joint_graph: %.3f, joint_graph_at_own_start: %.3f}}\n",
                  r, errors[r].linked ? 1 : 0, e_od.back(), e_pg.back(), m_od, m_pg, m_own);
    s << buf;
  }
  std::snprintf(buf, sizeof(buf),
                "mean_position_error_m_joint: {odometry: %.3f, joint_graph: %.3f}\n"
                "trajectory_error_frames: \"joint graph: %s; odometry: each robot aligned at its own true start\"\n",
                sum_od / double(n_all), sum_pg / double(n_all),
                prior ? "the prior map's frame, compared with the truth as it is"
                      : "robot 0's frame aligned to the truth at robot 0's start");
  s << buf;
  if (!std::isfinite(sum_pg) || !std::isfinite(sum_od))
    throw InputError("multi-robot: a trajectory error is not finite (non-finite poses in the odometry or the truth)");
  return s.str();
}

}  // namespace segmap::app
