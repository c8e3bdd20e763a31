// segmap-scan-stats: realism figures of a KITTI-format sequence, real or simulated
// (points per scan, range histogram, ground returns, points per beam, intensity, class mix,
// segments per scan and their class mix).

#include <cstdio>

#include "segmap/app/cli.hpp"
#include "segmap/app/yaml_config.hpp"
#include "segmap/io/kitti.hpp"
#include "segmap/segmentation/pipeline.hpp"
#include "segmap/sim/scan_stats.hpp"

using namespace segmap;

int main(int argc, char** argv) {
  CLI::App app{"Print realism figures of the scans of a KITTI-format sequence.", "segmap-scan-stats"};
  std::string root, sequence = "00";
  std::string seg_config;
  std::size_t every = 1, max_scans = 0;
  bool no_segments = false;
  app.add_option("--kitti", root, "Dataset folder (holds sequences/); required")->required();
  app.add_option("--sequence", sequence, "Sequence id")->capture_default_str();
  app.add_option("--every", every, "Use every N-th scan present")->capture_default_str();
  app.add_option("--max-scans", max_scans, "At most this many scans (0: all)")->capture_default_str();
  app.add_option("--segmentation", seg_config,
                 "Segmentation config for the segments-per-scan rows (default: the built-in defaults, "
                 "which are configs/segmentation/kitti.yaml's)");
  app.add_flag("--no-segments", no_segments, "Skip the segments-per-scan rows (faster)");
  return app::run(app, argc, argv, [&] {
    segmentation::SegmentationPipelineConfig seg;
    if (!seg_config.empty()) seg = app::load_config<segmentation::SegmentationPipelineConfig>(seg_config);
    const auto seq = io::KittiSequence::open(root, sequence);
    std::vector<sim::ScanStats> stats;
    const auto& frames = seq.frames();
    for (std::size_t i = 0; i < frames.size(); i += std::max<std::size_t>(1, every)) {
      if (max_scans && stats.size() >= max_scans) break;
      // Motion-compensated as real KITTI's scans are (de-skewed when the sequence needs it).
      stats.push_back(sim::scan_stats(seq.read_scan_deskewed(frames[i]), no_segments ? nullptr : &seg));
    }
    std::fputs(sim::format_stats(root + " sequence " + sequence, stats).c_str(), stdout);
    return 0;
  });
}
