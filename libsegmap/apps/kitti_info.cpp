// segmap-kitti-info: what a KITTI-format sequence folder holds, checked on the way.

#include <cstdio>

#include "segmap/app/progress.hpp"
#include "segmap/app/cli.hpp"
#include "segmap/app/scan_source.hpp"
#include "segmap/io/kitti.hpp"

using namespace segmap;

namespace {

// "0-5, 15"
std::string frame_ranges(const std::vector<std::size_t>& frames) {
  std::string s;
  for (std::size_t i = 0; i < frames.size();) {
    std::size_t j = i;
    while (j + 1 < frames.size() && frames[j + 1] == frames[j] + 1) ++j;
    if (!s.empty()) s += ", ";
    s += std::to_string(frames[i]);
    if (j > i) s += "-" + std::to_string(frames[j]);
    i = j + 1;
  }
  return s;
}

double trajectory_length(const PoseList& poses) {
  double len = 0;
  for (std::size_t i = 1; i < poses.size(); ++i)
    len += (poses[i].translation() - poses[i - 1].translation()).norm();
  return len;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Summarise a drive (a KITTI odometry sequence, a folder of scans or a bag: scans, poses, times, labels) "
               "and check its files.",
               "segmap-kitti-info"};
  app::CommonOptions common;
  app::ScanSourceOptions source;
  app::add_common_options(app, common);
  app::add_scan_source_options(app, source);

  return app::run(app, argc, argv, [&] {
    app::set_verbose(common.verbose);
    io::KittiReaderConfig cfg;
    if (app::load_or_print(common, cfg)) return 0;
    const auto seq = app::open_scan_source(source, cfg);
    const auto& frames = seq.frames();
    // Every scan is read, so that what the other programs would count and warn about is reported here.
    io::Scan first;
    std::size_t points = 0;
    {
      app::Progress progress("reading scans", frames.size(), "scans", frames.size() > 200);
      for (std::size_t k = 0; k < frames.size(); ++k) {
        io::Scan scan = seq.read_scan(frames[k]);
        points += scan.points.size();
        if (k == 0) first = std::move(scan);
        progress.add();
      }
      progress.finish();
    }
    const auto problems = seq.scan_problems();
    for (const std::string& m : problems.messages()) app::warn("sequence " + seq.sequence() + ": " + m);

    std::printf("sequence:       %s (%s)\n", seq.sequence().c_str(), seq.sequence_dir().c_str());
    std::printf("%s%zu (frames %s)\n", source.bag.empty() ? "scan files:     " : "scans:          ", frames.size(),
                frame_ranges(frames).c_str());
    if (seq.has_poses()) {
      std::printf("poses:          %zu (%s)\n", seq.num_poses(), seq.poses_path().c_str());
      std::printf("trajectory:     %.1f m over all poses\n", trajectory_length(seq.poses_cam0()));
    } else {
      std::printf("poses:          none (%s)\n", source.is_kitti() ? (seq.poses_path().string() + " not found").c_str()
                                                                : "no trajectory given");
    }
    std::printf("times:          %s\n", seq.has_times() ? seq.times_path().c_str() : "none (10 Hz assumed)");
    std::printf("first scan:     frame %zu, %zu points\n", frames.front(), first.points.size());
    std::printf("points:         %zu in all scans (%.0f a scan)\n", points, double(points) / double(frames.size()));
    std::printf("%s", problems.yaml().c_str());
    std::size_t labelled = 0;
    for (std::size_t f : frames) labelled += seq.has_label_file(f) ? 1 : 0;
    std::printf("labels:         %s (%zu of %zu scans)\n", labelled ? "yes" : "no", labelled, frames.size());
    if (source.is_kitti()) std::printf("calibration:    Tr%s\n", seq.calibration().P ? " and P0..P3" : " only");
    else std::printf("calibration:    none (poses are the sensor's)\n");
    std::printf("motion:         %s (motion_compensated: %s)\n",
                seq.needs_deskew() ? "not compensated: the programs de-skew each scan with the motion of the poses"
                                   : "compensated: the programs use the scans as they are",
                cfg.motion_compensated.c_str());
    return 0;
  });
}
