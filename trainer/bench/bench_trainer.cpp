// bench_trainer: seconds per training step at batch 64 and milliseconds per descriptor
// (batch 1 and batched) for SegMap and SegMini on random occupancy grids.
//
//   build-*/bin/bench_trainer [--threads 2] [--steps 3] [--batch 64] [--segments 256]
//                             [--describe-batch B] [--only segmap|segmini] [--skip-train]
//                             [--sweep] [--model runs/NAME/model.pt]
//
// "b=N" describes --segments segments per call in forward passes of --describe-batch
// (default: CnnDescriberConfig's batch_size); --sweep times the optimised encoder for
// several forward-pass sizes side by side. Per-descriptor times are medians over calls.

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>
#include <ctime>

#include <unistd.h>

#include "segmap/description/cnn_descriptor.hpp"
#include "segmap/trainer/training.hpp"

using namespace segmap;

namespace {

trainer::TrainConfig preset(const std::string& name, int threads) {
  trainer::TrainConfig c;
  c.threads = threads;
  if (name == "segmini") {
    c.model.architecture = "segmini";
    c.model.conv1_filters = 16;
    c.model.conv2_filters = 32;
    c.model.conv3_filters = 32;
    c.model.fc_size = 256;
    c.model.decoder_channels = 16;
  }
  return c;
}

// Process CPU seconds (all threads): on a loaded machine wall time says little, CPU time still does.
double cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double g_last_cpu_ms = 0;  // CPU ms per descriptor of the last ms_per_descriptor call

// Median wall ms per descriptor over `repeats` calls that each describe `batch` segments.
double ms_per_descriptor(const description::CnnDescriber& d, int batch, int repeats) {
  const auto& p = d.preprocessing();
  std::mt19937 rng(1);
  std::vector<float> vox(static_cast<std::size_t>(batch) * p.cells()), sc(static_cast<std::size_t>(batch) * 3, 0.1f);
  for (auto& v : vox) v = (rng() % 20 == 0) ? 1.f : 0.f;
  for (int w = 0; w < 3; ++w) d.describe_voxels(vox.data(), sc.data(), static_cast<std::size_t>(batch));
  std::vector<double> ms;
  const double c0 = cpu_seconds();
  for (int r = 0; r < repeats; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    d.describe_voxels(vox.data(), sc.data(), static_cast<std::size_t>(batch));
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count() / batch);
  }
  g_last_cpu_ms = 1000.0 * (cpu_seconds() - c0) / (static_cast<double>(repeats) * batch);
  std::nth_element(ms.begin(), ms.begin() + static_cast<std::ptrdiff_t>(ms.size() / 2), ms.end());
  return ms[ms.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  int threads = 2, steps = 3, batch = 64, segments = 256;
  int describe_batch = description::CnnDescriberConfig{}.batch_size;
  bool skip_train = false, sweep = false, recipe = false;
  std::string only, model;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&] { return i + 1 < argc ? std::string(argv[++i]) : std::string(); };
    if (a == "--threads") threads = std::atoi(next().c_str());
    else if (a == "--steps") steps = std::atoi(next().c_str());
    else if (a == "--batch") batch = std::atoi(next().c_str());
    else if (a == "--describe-batch") describe_batch = std::atoi(next().c_str());
    else if (a == "--segments") segments = std::atoi(next().c_str());
    else if (a == "--sweep") sweep = true;
    else if (a == "--recipe") recipe = true;
    else if (a == "--only") only = next();
    else if (a == "--skip-train") skip_train = true;
    else if (a == "--model") model = next();
    else {
      std::fprintf(stderr, "usage: %s [--threads N] [--steps N] [--batch N] [--segments N] [--describe-batch N] "
                           "[--only segmap|segmini] [--skip-train] [--sweep] [--recipe] [--model FILE.pt]\n", argv[0]);
      return 2;
    }
  }
  if (!model.empty()) {  // time a trained model (e.g. runs/NAME/model.pt) as deployed
    description::CnnDescriberConfig c;
    c.threads = threads;
    c.batch_size = describe_batch;
    const description::CnnDescriber d(model, c);
    const double one = ms_per_descriptor(d, 1, 30), c1 = g_last_cpu_ms;
    const double many = ms_per_descriptor(d, segments, 5), cn = g_last_cpu_ms;
    std::printf("%s (%s, %dx%dx%d, %d-d): %.2f ms [CPU %.2f] per descriptor at batch 1, %.2f [%.2f] for %d "
                "segments in passes of %d\n",
                model.c_str(), d.architecture().c_str(), d.preprocessing().grid_x, d.preprocessing().grid_y,
                d.preprocessing().grid_z, d.descriptor_size(), one, c1, many, cn, segments, describe_batch);
    return 0;
  }
  if (recipe) {  // training-step cost of the recipe options, side by side, median of `steps` steps each
    std::printf("threads %d, batch %d: seconds per training step (wall [CPU])\n", threads, batch);
    for (const std::string name : {"segmap", "segmini"}) {
      if (!only.empty() && only != name) continue;
      for (double f : {1.0, 0.5, 0.25, 0.0})
        for (int variant = 0; variant < (f == 1.0 ? 4 : 2); ++variant) {
          const bool bf16 = variant % 2 == 1;
          auto cfg = preset(name, threads);
          cfg.decoder_batch = variant >= 2 ? 16 : 0;
          if (f > 0) cfg.loss.reconstruction_fraction = f;
          else cfg.loss.reconstruction_weight = 0;
          cfg.bf16_autocast = bf16;
          double cpu = 0;
          const double wall = trainer::time_train_steps(cfg, 1778, batch, steps, &cpu);
          std::printf("%-8s reconstruction_fraction %-5s %-5s decoder passes of %-3d %6.3f [%6.3f]\n", name.c_str(),
                      f > 0 ? std::to_string(f).substr(0, 4).c_str() : "none", bf16 ? "bf16" : "fp32",
                      cfg.decoder_batch > 0 ? cfg.decoder_batch : batch, wall, cpu);
          std::fflush(stdout);
        }
    }
    return 0;
  }
  const auto dir = std::filesystem::temp_directory_path() / ("bench_trainer-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  if (sweep) {  // forward-pass size of the optimised encoder, side by side
    const int sizes[] = {1, 2, 4, 8, 16, 32, 64, 256};
    std::printf("threads %d: optimised encoder, wall ms per descriptor (median of 5 calls of %d segments) "
                "by forward-pass size\n%-8s", threads, segments, "model");
    for (int b : sizes) std::printf(" %7d", b);
    std::printf("\n");
    for (const std::string name : {"segmap", "segmini"}) {
      if (!only.empty() && only != name) continue;
      const auto path = dir / (name + ".pt");
      trainer::export_initial_model(preset(name, threads), 100, path);
      std::printf("%-8s", name.c_str());
      for (int b : sizes) {
        description::CnnDescriberConfig c;
        c.threads = threads;
        c.batch_size = b;
        const description::CnnDescriber d(path, c);
        std::printf(" %7.2f", ms_per_descriptor(d, segments, 5));
        std::fflush(stdout);
      }
      std::printf("\n");
    }
    std::filesystem::remove_all(dir);
    return 0;
  }
  std::printf("threads %d, train batch %d; b=N: %d segments per call in forward passes of %d\n", threads, batch,
              segments, describe_batch);
  std::printf("wall ms per descriptor, [CPU ms of all threads in brackets]\n");
  std::printf("%-8s %14s %18s %18s %18s %18s\n", "model", "s/step", "plain b=1", "plain b=N", "optimised b=1",
              "optimised b=N");
  for (const std::string name : {"segmap", "segmini"}) {
    if (!only.empty() && only != name) continue;
    const auto cfg = preset(name, threads);
    double step_cpu = 0;
    const double step = skip_train ? 0.0 : trainer::time_train_steps(cfg, 100, batch, steps, &step_cpu);
    const auto path = dir / (name + ".pt");
    trainer::export_initial_model(cfg, 100, path);
    description::CnnDescriberConfig plain;
    plain.threads = threads;
    plain.optimize = false;
    plain.batch_size = describe_batch;
    description::CnnDescriberConfig opt = plain;
    opt.optimize = true;
    const description::CnnDescriber d_plain(path, plain), d_opt(path, opt);
    double wall[4], cpu[4];
    wall[0] = ms_per_descriptor(d_plain, 1, 30), cpu[0] = g_last_cpu_ms;
    wall[1] = ms_per_descriptor(d_plain, segments, 5), cpu[1] = g_last_cpu_ms;
    wall[2] = ms_per_descriptor(d_opt, 1, 30), cpu[2] = g_last_cpu_ms;
    wall[3] = ms_per_descriptor(d_opt, segments, 5), cpu[3] = g_last_cpu_ms;
    std::printf("%-8s %6.2f [%5.2f]", name.c_str(), step, step_cpu);
    for (int k = 0; k < 4; ++k) std::printf(" %8.2f [%6.2f]", wall[k], cpu[k]);
    std::printf("\n");
    std::fflush(stdout);
  }
  std::filesystem::remove_all(dir);
  return 0;
}
