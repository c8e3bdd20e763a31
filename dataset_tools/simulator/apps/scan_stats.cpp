// segmap-scan-stats: realism figures of a KITTI-format sequence, real or simulated
// (points per scan, range histogram, ground returns, points per beam, intensity, class mix,
// segments per scan and their class mix); with --segment-stats also the figures of every
// segment of each scan segmented on its own (CSV and a markdown summary) and the noise of the
// raw points on planar patches.

#include <cstdio>
#include <set>

#include "segmap/app/cli.hpp"
#include "segmap/app/yaml_config.hpp"
#include "segmap/common/error.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/io/kitti.hpp"
#include "segmap/segmentation/pipeline.hpp"
#include "segmap/sim/scan_stats.hpp"

using namespace segmap;

namespace {

// "0-5,15" -> {0, 1, 2, 3, 4, 5, 15}.
std::set<std::size_t> parse_frames(const std::string& text) {
  std::set<std::size_t> out;
  std::size_t pos = 0;
  while (pos < text.size()) {
    const std::size_t comma = std::min(text.find(',', pos), text.size());
    const std::string item = text.substr(pos, comma - pos);
    const std::size_t dash = item.find('-');
    try {
      std::size_t used = 0;
      if (dash == std::string::npos) {
        out.insert(std::stoul(item, &used));
        if (used != item.size()) throw std::invalid_argument(item);
      } else {
        std::size_t u2 = 0;
        const std::size_t a = std::stoul(item.substr(0, dash), &used), b = std::stoul(item.substr(dash + 1), &u2);
        if (used != dash || u2 != item.size() - dash - 1 || b < a) throw std::invalid_argument(item);
        for (std::size_t f = a; f <= b; ++f) out.insert(f);
      }
    } catch (const std::logic_error&) {
      throw ConfigError("--frames: '" + item + "' is not a frame or a range A-B (e.g. 0-5,15)");
    }
    pos = comma + 1;
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Print realism figures of the scans of a KITTI-format sequence.", "segmap-scan-stats"};
  std::string root, sequence = "00";
  std::string seg_config, segment_csv, patch_csv, frames_text;
  std::size_t every = 1, max_scans = 0;
  bool no_segments = false;
  app.add_option("--kitti", root, "Dataset folder (holds sequences/); required")->required();
  app.add_option("--sequence", sequence, "Sequence id")->capture_default_str();
  app.add_option("--every", every, "Use every N-th scan present")->capture_default_str();
  app.add_option("--max-scans", max_scans, "At most this many scans (0: all)")->capture_default_str();
  app.add_option("--frames", frames_text,
                 "Only these frames, e.g. 0-5,15 (each must be present; --every and --max-scans apply after)");
  app.add_option("--segmentation", seg_config,
                 "Segmentation config for the segments-per-scan rows (default: the built-in defaults, "
                 "which are configs/segmentation/kitti.yaml's)");
  app.add_flag("--no-segments", no_segments, "Skip the segments-per-scan rows (faster)");
  app.add_option("--segment-stats", segment_csv,
                 "Write the figures of every segment of each scan, segmented on its own at the sequence's pose, "
                 "to this CSV (one row a segment) and print their summary");
  app.add_option("--planar-stats", patch_csv,
                 "With --segment-stats: CSV of the planar patches of the raw points (default: the segment CSV's "
                 "name with _planar before .csv)");
  return app::run(app, argc, argv, [&] {
    segmentation::SegmentationPipelineConfig seg;
    if (!seg_config.empty()) seg = app::load_config<segmentation::SegmentationPipelineConfig>(seg_config);
    if (!patch_csv.empty() && segment_csv.empty()) throw ConfigError("--planar-stats needs --segment-stats");
    if (!segment_csv.empty() && patch_csv.empty()) {
      patch_csv = segment_csv;
      const auto dot = patch_csv.rfind(".csv");
      if (dot != std::string::npos && dot + 4 == patch_csv.size()) patch_csv.resize(dot);
      patch_csv += "_planar.csv";
    }
    const auto seq = io::KittiSequence::open(root, sequence);
    std::vector<std::size_t> frames = seq.frames();
    if (!frames_text.empty()) {
      const auto wanted = parse_frames(frames_text);
      const std::set<std::size_t> present(frames.begin(), frames.end());
      for (auto f : wanted)
        if (!present.count(f)) throw InputError("--frames: frame " + std::to_string(f) + " is not in " + root);
      frames.assign(wanted.begin(), wanted.end());
    }
    std::vector<sim::ScanStats> stats;
    std::vector<sim::SegmentFeatures> segments;
    std::vector<sim::PlanarPatch> patches;
    std::string seg_rows = sim::segment_csv_header(), patch_rows = sim::patch_csv_header();
    const sim::SegmentStatsConfig seg_stats_cfg;
    if (!segment_csv.empty() && !seq.has_poses())
      std::fprintf(stderr, "segmap-scan-stats: %s has no poses; segmenting every scan at the identity pose\n",
                   root.c_str());
    for (std::size_t i = 0; i < frames.size(); i += std::max<std::size_t>(1, every)) {
      if (max_scans && stats.size() >= max_scans) break;
      // Motion-compensated as real KITTI's scans are (de-skewed when the sequence needs it).
      const io::Scan scan = seq.read_scan_deskewed(frames[i]);
      if (segment_csv.empty()) {
        stats.push_back(sim::scan_stats(scan, no_segments ? nullptr : &seg));
        continue;
      }
      stats.push_back(sim::scan_stats(scan, nullptr));
      const Pose T = seq.has_poses() ? seq.pose_velo(frames[i]) : Pose::Identity();
      auto s = sim::segment_scan_stats(scan, T, seg, seg_stats_cfg, sequence);
      sim::add_segment_counts(s, stats.back());
      for (const auto& f : s.segments) seg_rows += sim::segment_csv_row(f);
      for (const auto& p : s.patches) patch_rows += sim::patch_csv_row(p);
      segments.insert(segments.end(), s.segments.begin(), s.segments.end());
      patches.insert(patches.end(), s.patches.begin(), s.patches.end());
    }
    std::fputs(sim::format_stats(root + " sequence " + sequence, stats).c_str(), stdout);
    if (!segment_csv.empty()) {
      io::write_file_atomic(segment_csv, seg_rows);
      io::write_file_atomic(patch_csv, patch_rows);
      std::fputs(sim::format_segment_summary(root + " sequence " + sequence, segments, patches).c_str(), stdout);
      std::printf("\nwrote %s (%zu segments) and %s (%zu planar patches)\n", segment_csv.c_str(), segments.size(),
                  patch_csv.c_str(), patches.size());
    }
    return 0;
  });
}
