// segmap-localize --robots N: the sequence split into N simultaneous drives, one thread each,
// localized against one central map (ground-truth poses), with the associations and the
// bandwidth table. Not yet a configuration of SegMapSystem (issue 16: one pose graph per robot
// and inter-robot constraints are still to come).
#include "localize_robots.hpp"

#include <chrono>
#include <cstdio>
#include <memory>
#include <thread>

#include "segmap/app/progress.hpp"
#include "segmap/common/error.hpp"
#include "segmap/localization/map_file.hpp"
#include "localize_csv.hpp"

namespace segmap::app {

namespace {
using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }
}  // namespace

std::string run_robots(int robots, const io::KittiSequence& gt_seq, const std::vector<std::size_t>& frames,
                       const localization::LocalizerConfig& localizer,
                       const segmentation::SegmentationPipelineConfig& segmentation,
                       const recognition::SegmentMapConfig& map_config, localization::SegmentDescriber& describer,
                       const std::string& map_out, std::ostringstream& csv, std::vector<Timing>& timings) {
  std::ostringstream summary;
  const std::size_t n_r = static_cast<std::size_t>(robots);
  const std::size_t per = frames.size() / n_r;
  if (per < 10) throw ConfigError("--robots " + std::to_string(robots) + " leaves fewer than 10 scans per robot");
  std::vector<std::unique_ptr<localization::Localizer>> locs;
  for (std::size_t r = 0; r < n_r; ++r)
    locs.push_back(std::make_unique<localization::Localizer>(localizer, segmentation, describer,
                                                             static_cast<std::uint16_t>(r), false));
  recognition::SegmentMap map(describer.dim(), map_config);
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
      descriptor_bytes += tms[r].t.described_segments * (static_cast<std::size_t>(describer.dim()) * 4 + 36);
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
  if (!map_out.empty())
    localization::save_map_file(map_out, map, describer.signature(), {}, false, "segmap-localize --robots");
  return summary.str();
}

}  // namespace segmap::app
