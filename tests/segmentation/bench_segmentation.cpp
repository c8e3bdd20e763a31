// Benchmark: time per scan of SegmentationPipeline::process (ground removal + local map
// update + incremental segmentation + track bookkeeping) on full-resolution scans.
//
//   bench_segmentation [--kitti DIR] [--sequence ID] [--count N] [--repeat N] [--sim-scans N]
//
// Real scans: sequence 00 of DIR (default $SEGMAP_KITTI_FIXTURES), every scan present, the
// sequence run N times with a fresh pipeline. Simulated: a synthetic street with facades,
// cars, poles and bushes (64 beams x 2000 azimuths, 80 m range) driven at 1 m per scan. Wall-clock and
// thread-CPU time are reported; the CPU time is what one core costs when the machine is shared.

#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "segmap/io/kitti.hpp"
#include "segmap/segmentation/pipeline.hpp"
#include "synthetic_scene.hpp"

using namespace segmap;
using namespace segmap::segmentation;

namespace {

double cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}
double wall_ms() {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
double pct(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5)];
}

struct Input {
  PointCloud points;
  std::vector<PointLabel> labels;
  Pose pose;
  double time;
  std::size_t frame;
};

void run(const char* name, const std::vector<Input>& scans, int repeat) {
  std::vector<double> wall, cpu, ground, map, seg;
  std::size_t points = 0;
  for (int r = 0; r < repeat; ++r) {
    SegmentationPipeline pipe{SegmentationPipelineConfig{}};
    for (const Input& s : scans) {
      const double w0 = wall_ms(), c0 = cpu_ms();
      const auto& res = pipe.process(s.points, s.labels, s.pose, s.time, s.frame);
      cpu.push_back(cpu_ms() - c0);
      wall.push_back(wall_ms() - w0);
      ground.push_back(res.ground_ms);
      map.push_back(res.map_ms);
      seg.push_back(res.segmentation_ms + res.tracks_ms);
      points += s.points.size();
    }
  }
  std::printf(
      "%s: %zu scans x %d, %.0f points per scan\n"
      "  cpu  ms/scan: median %.1f  p10 %.1f  p90 %.1f  max %.1f\n"
      "  wall ms/scan: median %.1f  p10 %.1f  p90 %.1f  max %.1f\n"
      "  wall median ms: ground %.1f, map %.1f, segmentation + tracks %.1f\n",
      name, scans.size(), repeat, static_cast<double>(points) / static_cast<double>(wall.size()), pct(cpu, 0.5),
      pct(cpu, 0.1), pct(cpu, 0.9), pct(cpu, 1.0), pct(wall, 0.5), pct(wall, 0.1), pct(wall, 0.9), pct(wall, 1.0),
      pct(ground, 0.5), pct(map, 0.5), pct(seg, 0.5));
}

}  // namespace

int main(int argc, char** argv) {
  std::string kitti = std::getenv("SEGMAP_KITTI_FIXTURES") ? std::getenv("SEGMAP_KITTI_FIXTURES") : "";
  int repeat = 5, sim_scans = 40;
  std::string sequence = "00";
  std::size_t count = 0;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--kitti") && i + 1 < argc) kitti = argv[++i];
    else if (!std::strcmp(argv[i], "--repeat") && i + 1 < argc) repeat = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--sequence") && i + 1 < argc) sequence = argv[++i];
    else if (!std::strcmp(argv[i], "--count") && i + 1 < argc) count = std::strtoul(argv[++i], nullptr, 10);
    else if (!std::strcmp(argv[i], "--sim-scans") && i + 1 < argc) sim_scans = std::atoi(argv[++i]);
    else {
      std::fprintf(stderr, "usage: %s [--kitti DIR] [--sequence ID] [--count N] [--repeat N] [--sim-scans N]\n",
                   argv[0]);
      return 2;
    }
  }
  if (!kitti.empty()) {
    const auto seq = io::KittiSequence::open(kitti, sequence);
    std::vector<Input> scans;
    for (std::size_t f : seq.frames()) {
      if (count && scans.size() == count) break;
      auto s = seq.read_scan(f);
      scans.push_back({std::move(s.points), std::move(s.labels), seq.pose_velo(f), seq.time(f), f});
    }
    run((kitti + " sequence " + sequence).c_str(), scans, repeat);
  } else {
    std::printf("KITTI: skipped (no --kitti DIR and SEGMAP_KITTI_FIXTURES unset)\n");
  }
  {
    const auto scene = test::street_scene(sim_scans + 10.0, 1);
    test::LidarModel lidar;
    lidar.azimuths = 2000;
    lidar.max_range = 80;
    std::vector<Input> scans;
    for (int k = 0; k < sim_scans; ++k) {
      const Pose T = test::sensor_pose(scene, 1.0 * k, 0, 0, lidar);
      auto s = test::simulate(scene, T, lidar);
      scans.push_back({std::move(s.points), std::move(s.labels), T, 0.1 * k, static_cast<std::size_t>(k)});
    }
    run("synthetic street (simulated scans)", scans, std::max(1, repeat / 3));
  }
  return 0;
}
