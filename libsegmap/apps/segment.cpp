// segmap-segment: runs the segmentation pipeline over a drive (app/scan_source.hpp), prints the
// segments and the time of every scan, and exports the segments as PLY/PCD.

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <numeric>
#include <vector>

#include "segmap/app/cli.hpp"
#include "segmap/app/progress.hpp"
#include "segmap/common/statistics.hpp"
#include "segmap/app/scan_source.hpp"
#include "segmap/io/kitti.hpp"
#include "segmap/segmentation/pipeline.hpp"
#include "segmap/io/cloud_export.hpp"

using namespace segmap;
using namespace segmap::segmentation;

namespace {

double percentile(const std::vector<double>& v, double q) { return percentile_interpolated(v, q); }

void add_last_observations(const std::vector<Track>& tracks, std::vector<io::ExportSegment>& out) {
  for (const Track& t : tracks)
    if (!t.observations.empty()) out.push_back({t.id, t.observations.back().points});
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Segment a drive (a KITTI sequence, a folder of scans or a bag) incrementally: per scan, the ground is removed, the local map "
               "updated and its new voxels segmented. Prints segment counts and times per scan; exports "
               "segments coloured by id.",
               "segmap-segment"};
  app::CommonOptions common;
  app::ScanSourceOptions source;
  std::string out, scans_dir, poses_file;
  std::size_t first = 0, count = 0;
  int repeat = 1;
  bool quiet = false, no_labels = false;
  app::add_common_options(app, common);
  app::add_scan_source_options(app, source);
  app.add_option("--out", out,
                 "Write the last observation of every track of the sequence to this .ply or .pcd file")
      ->check(segmap::app::output_check(segmap::io::OutputKind::File));
  app.add_option("--scans-out", scans_dir,
                 "Write the reportable segments after every scan to DIR/NNNNNN.ply")
      ->check(segmap::app::output_check(segmap::io::OutputKind::Folder));
  app.add_option("--poses", poses_file, "Poses file (KITTI format, one a scan) instead of the drive's own (<kitti>/poses/<sequence>.txt, "
                 "--trajectory, the bag's odometry)");
  app.add_option("--first", first, "First frame to process (default: the first present)");
  app.add_option("--count", count, "Number of scans to process (default: all)");
  app.add_option("--repeat", repeat,
                 "Run the whole sequence this many times (timing; the summary covers all runs)")
      ->check(CLI::Range(1, 1000));
  app.add_flag("--quiet", quiet, "No line per scan, only the summary");
  app.add_flag("--no-labels", no_labels, "Do not read SemanticKITTI labels even when present");

  return app::run(app, argc, argv, [&] {
    app::set_verbose(common.verbose);
    SegmentationPipelineConfig cfg;
    if (app::load_or_print(common, cfg)) return 0;
    io::KittiReaderConfig kcfg;
    kcfg.poses_file = poses_file;
    const auto seq = app::open_scan_source(source, kcfg);
    if (!seq.has_poses())
      throw InputError(seq.poses_path().string() + ": no poses; segmentation needs the pose of every scan");
    std::vector<std::size_t> frames;
    for (std::size_t f : seq.frames())
      if (f >= first) frames.push_back(f);
    if (count > 0 && frames.size() > count) frames.resize(count);
    if (frames.empty()) throw InputError("no scans to process in " + seq.sequence_dir().string());

    std::vector<double> times, ground_ms, map_ms, seg_ms;
    std::size_t tracks = 0, observations = 0, merges = 0;
    GroundScore ground_score;
    std::size_t scored_scans = 0;
    std::vector<io::ExportSegment> exported;
    for (int run = 0; run < repeat; ++run) {
      SegmentationPipeline pipe(cfg);
      app::Progress progress("segment", frames.size(), "scans", quiet);
      auto take = [&](const std::vector<Track>& done) {
        tracks += done.size();
        for (const Track& t : done) observations += t.observations.size();
        if (run == 0 && !out.empty()) add_last_observations(done, exported);
      };
      for (std::size_t f : frames) {
        // In the frame of its pose (de-skewed with the motion of the poses when the scans need it).
        const auto scan = seq.read_scan_deskewed(f, !no_labels);
        const auto& r = pipe.process(scan.points, scan.labels, seq.pose_velo(f), seq.time(f), f);
        times.push_back(r.total_ms());
        ground_ms.push_back(r.ground_ms);
        map_ms.push_back(r.map_ms);
        seg_ms.push_back(r.segmentation_ms + r.tracks_ms);
        merges += r.merges.size();
        take(r.completed);
        if (run == 0 && !scan.labels.empty() && cfg.ground_removal.enabled) {
          ground_score += score_ground(r.ground_mask, scan.labels);
          ++scored_scans;
        }
        if (!quiet && run == 0)
          std::printf(
              "scan %06zu: %zu points, %zu ground, %zu new voxels, %zu voxels, %zu segments (%zu in all), "
              "%zu merges, %zu tracks completed, %.1f ms (ground %.1f, map %.1f, segmentation %.1f)\n",
              f, r.input_points, r.ground_points, r.newly_active_voxels, r.num_voxels,
              r.num_reportable_segments, r.num_segments, r.merges.size(), r.completed.size(), r.total_ms(),
              r.ground_ms, r.map_ms, r.segmentation_ms + r.tracks_ms);
        if (!scans_dir.empty() && run == 0) {
          std::vector<io::ExportSegment> now;
          for (auto& s : pipe.segments()) now.push_back({s.id, std::move(s.points)});
          write_segments(std::filesystem::path(scans_dir) / (io::frame_name(f) + ".ply"), now);
        }
        if (quiet) progress.add();
      }
      take(pipe.flush());
      if (quiet) progress.finish();
    }
    if (!out.empty()) {
      write_segments(out, exported);
      std::printf("wrote %zu segments to %s\n", exported.size(), out.c_str());
    }
    for (const std::string& m : seq.scan_problems().messages()) app::warn(m);
    const auto runs = static_cast<std::size_t>(repeat);
    std::printf("scans: %zu x %d, tracks with observations: %zu, observations: %zu, merges: %zu\n",
                frames.size(), repeat, tracks / runs, observations / runs, merges / runs);
    if (seq.needs_deskew())
      std::printf("scans de-skewed with the motion of their poses (not motion-compensated: --motion-compensated %s)\n",
                  source.motion_compensated.empty() ? "auto" : source.motion_compensated.c_str());
    std::printf("time per scan [ms]: median %.1f, p10 %.1f, p90 %.1f, max %.1f, mean %.1f\n",
                percentile(times, 0.5), percentile(times, 0.1), percentile(times, 0.9),
                *std::max_element(times.begin(), times.end()),
                std::accumulate(times.begin(), times.end(), 0.0) / static_cast<double>(times.size()));
    if (scored_scans)
      std::printf("ground vs SemanticKITTI ground classes (%zu labelled scans): precision %.4f, recall %.4f\n",
                  scored_scans, ground_score.precision(), ground_score.recall());
    std::printf("median [ms]: ground %.1f, map %.1f, segmentation + tracks %.1f\n", percentile(ground_ms, 0.5),
                percentile(map_ms, 0.5), percentile(seg_ms, 0.5));
    return 0;
  });
}
