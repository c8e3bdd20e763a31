// segmap-sim-bench: end-to-end simulator speed (scene update, ray casting, returns,
// labels, writing the files) in full-resolution scans per second; median of repeats.
//
//   segmap-sim-bench [CONFIG [SCANS [REPEATS [OUT [key=value ...]]]]]

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <sys/resource.h>

#include "segmap/app/yaml_config.hpp"
#include "segmap/sim/sequence_writer.hpp"

using namespace segmap;
namespace fs = std::filesystem;

namespace {

// CPU seconds of this process, all threads (user + system).
double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

}  // namespace

int main(int argc, char** argv) {
  const std::string config = argc > 1 ? argv[1] : std::string(SEGMAP_SIM_DEFAULT_CONFIG);
  const int scans = argc > 2 ? std::stoi(argv[2]) : 300;
  const int repeats = argc > 3 ? std::stoi(argv[3]) : 3;
  const fs::path out = argc > 4 ? fs::path(argv[4]) : fs::temp_directory_path() / "segmap-sim-bench";
  try {
    // Arguments after the output folder are overrides, key=value as with --set.
    std::vector<std::string> overrides{"output.max_scans=" + std::to_string(scans)};
    for (int i = 5; i < argc; ++i) overrides.emplace_back(argv[i]);
    auto cfg = app::load_config<sim::SimConfig>(config, overrides);
    const auto t0 = std::chrono::steady_clock::now();
    sim::Simulator simulator(cfg, "00");
    const double setup = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("config %s: %zu triangles, %d x %d rays per scan, %d threads, motion distortion %s; world + drive + BVH %.2f s\n",
                config.c_str(), simulator.world().mesh.num_triangles(), cfg.sensor.beams, cfg.sensor.azimuth_steps,
                cfg.output.threads, cfg.sensor.motion_distortion ? "on" : "off", setup);
    std::vector<double> total, scan, cpu;
    for (int r = 0; r < repeats; ++r) {
      fs::remove_all(out);
      const double c0 = cpu_seconds();
      const auto st = sim::write_sequence(simulator, out, "00");
      cpu.push_back(1000.0 * (cpu_seconds() - c0) / static_cast<double>(st.scans));
      total.push_back(static_cast<double>(st.scans) / st.total_s);
      scan.push_back(1000.0 * st.scan_s / static_cast<double>(st.scans));
      std::printf("run %d: %zu scans, %.1f scans/s end to end, %.2f ms per scan to make (%.0f points), %.2f s waiting for the writer, %.2f CPU-ms per scan (all threads, incl. writing)\n",
                  r + 1, st.scans, total.back(), scan.back(), static_cast<double>(st.points) / static_cast<double>(st.scans), st.wait_s, cpu.back());
    }
    std::sort(total.begin(), total.end());
    std::sort(scan.begin(), scan.end());
    std::sort(cpu.begin(), cpu.end());
    std::printf("median: %.1f scans/s end to end, %.2f ms per scan to make, %.2f CPU-ms per scan\n", total[total.size() / 2],
                scan[scan.size() / 2], cpu[cpu.size() / 2]);
    fs::remove_all(out);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "segmap-sim-bench: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
