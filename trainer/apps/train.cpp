// segmap-train: trains the SegMap descriptor (or a variant) on a segment dataset and exports
// TorchScript that libsegmap's CnnDescriber loads.

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <thread>

#include "segmap/app/cli.hpp"
#include "segmap/app/progress.hpp"
#include "segmap/dataset/segment_dataset.hpp"
#include "segmap/trainer/distributed.hpp"
#include "segmap/trainer/local_launcher.hpp"
#include "segmap/trainer/training.hpp"

using namespace segmap;
namespace fs = std::filesystem;

namespace {

std::string pct(double x) {
  if (std::isnan(x)) return "-";
  char b[32];
  std::snprintf(b, sizeof b, "%.1f%%", 100.0 * x);
  return b;
}
std::string num(double x) {
  if (std::isnan(x)) return "-";
  char b[32];
  std::snprintf(b, sizeof b, "%.4g", x);
  return b;
}

fs::path find_plot_script(const char* argv0) {
  std::vector<fs::path> candidates = {fs::path(SEGMAP_TRAINER_SCRIPTS) / "plot_losses.py"};
  std::error_code ec;
  const fs::path exe = fs::canonical(argv0, ec);
  if (!ec) candidates.push_back(exe.parent_path().parent_path() / "share" / "segmap" / "plot_losses.py");
  for (const auto& c : candidates)
    if (fs::exists(c)) return c;
  return {};
}

void plot(const fs::path& out, const char* argv0) {
  const fs::path script = find_plot_script(argv0);
  if (script.empty()) {
    app::warn("plot_losses.py not found: no loss plot (metrics.csv is written)");
    return;
  }
  app::run_python_script(script.string(), {(out / "metrics.csv").string(), (out / "loss.png").string()});
}

std::string own_executable(const char* argv0) {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string(argv0) : self.string();
}

// argv without --nproc N / --nproc=N.
std::vector<std::string> args_without_nproc(int argc, char** argv) {
  std::vector<std::string> out;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--nproc") {
      ++i;
      continue;
    }
    if (a.rfind("--nproc=", 0) == 0) continue;
    out.push_back(a);
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App cli{"Train the SegMap segment descriptor (or SegMini, classification-only, autoencoder, triplet, "
               "semantic head) with LibTorch and export TorchScript.",
               "segmap-train"};
  app::CommonOptions common;
  std::string data_path, val_path, out_dir;
  bool resume = false, no_plot = false, quiet = false;
  int nproc = 0;
  trainer::LaunchFlags launch_flags;
  int flag_rank = -1, flag_world = -1;
  app::add_common_options(cli, common);
  cli.add_option("--data", data_path, "Training dataset (HDF5 from segmap-dataset); required");
  cli.add_option("--val", val_path,
                 "Validation dataset; default: the observations of --data whose split is validation");
  cli.add_option("--out", out_dir, "Run folder (metrics.csv, loss.png, checkpoints/, model.pt); required")
      ->check(segmap::app::output_check(segmap::io::OutputKind::Folder));
  cli.add_flag("--resume", resume, "Continue the run in --out from its last checkpoint");
  app::add_shorthand(cli, common, "--epochs", "epochs", "Shorthand for --set epochs=N");
  app::add_shorthand(cli, common, "--batch-size", "batch_size", "Shorthand for --set batch_size=N");
  const CLI::Option* threads_opt =
      app::add_shorthand(cli, common, "--threads", "threads", "Shorthand for --set threads=N");
  app::add_shorthand(cli, common, "--seed", "seed", "Shorthand for --set seed=N");
  cli.add_flag("--no-plot", no_plot, "Do not draw loss.png");
  cli.add_flag("--quiet,-q", quiet, "No progress bars");
  cli.add_option("--nproc", nproc,
                 "Start N ranks of a distributed run on this machine (like torchrun --nproc_per_node), each with "
                 "cores/N LibTorch threads unless --threads is given; --batch-size is per rank")
      ->check(CLI::Range(1, 1024));
  cli.add_option("--rank", flag_rank, "This process's rank in a distributed run (overrides RANK, SLURM_PROCID)")
      ->check(CLI::NonNegativeNumber);
  cli.add_option("--world-size", flag_world, "Ranks of the distributed run (overrides WORLD_SIZE, SLURM_NTASKS)")
      ->check(CLI::PositiveNumber);
  cli.add_option("--master", launch_flags.master,
                 "HOST:PORT of rank 0's rendezvous store (overrides MASTER_ADDR, MASTER_PORT; "
                 "default 127.0.0.1:29500)");

  return app::run(cli, argc, argv, [&] {
    app::set_verbose(common.verbose);
    trainer::TrainConfig cfg;
    if (app::load_or_print(common, cfg)) return 0;
    if (data_path.empty()) throw ConfigError("--data FILE.h5 is required");
    if (out_dir.empty()) throw ConfigError("--out DIR is required");
    trainer::check_train_config(cfg);

    if (nproc > 0) {
      if (flag_rank >= 0 || flag_world >= 0 || !launch_flags.master.empty())
        throw ConfigError("--nproc starts its own ranks: it cannot be combined with --rank, --world-size or --master");
      trainer::LocalLaunch ll;
      ll.nproc = nproc;
      ll.executable = own_executable(argv[0]);
      ll.args = args_without_nproc(argc, argv);
      if (threads_opt->count() == 0) ll.threads = std::max(1, static_cast<int>(std::thread::hardware_concurrency()) / nproc);
      ll.grace_s = cfg.distributed.timeout_s + 15;
      return trainer::run_local_ranks(
          ll, [](const std::string& m) { std::fprintf(stderr, "segmap-train: %s\n", m.c_str()); });
    }
    if (flag_rank >= 0) launch_flags.rank = flag_rank;
    if (flag_world >= 0) launch_flags.world_size = flag_world;
    const trainer::Launch launch = trainer::resolve_launch(launch_flags);
    std::shared_ptr<trainer::Cluster> cluster;
    if (launch.world_size > 1) cluster = trainer::join_cluster(launch, cfg.distributed);
    const bool writer = launch.rank == 0;
    try {
      if (cluster) {
        trainer::check_same_file_on_all_ranks(*cluster, data_path, "--data");
        if (!val_path.empty()) trainer::check_same_file_on_all_ranks(*cluster, val_path, "--val");
      }
      const auto data = dataset::read_hdf5(data_path);
      std::unique_ptr<dataset::SegmentDataset> val;
      if (!val_path.empty()) val = std::make_unique<dataset::SegmentDataset>(dataset::read_hdf5(val_path));
      if (cluster && writer)
        std::fprintf(stderr, "segmap-train: %d ranks (rendezvous at %s:%d), global batch %d = %d x %d\n",
                     launch.world_size, launch.master_addr.c_str(), launch.master_port,
                     launch.world_size * cfg.batch_size, launch.world_size, cfg.batch_size);

      std::unique_ptr<app::Progress> bar;
      trainer::TrainCallbacks cb;
      if (writer) {
        cb.epoch_begin = [&](int e, std::size_t total) {
          bar = std::make_unique<app::Progress>("epoch " + std::to_string(e) + "/" + std::to_string(cfg.epochs), total,
                                                "samples", !quiet);
        };
        cb.step = [&](std::size_t done) { bar->set(done); };
        cb.epoch_end = [&](const trainer::EpochMetrics& r) {
          bar->finish();
          bar.reset();
          std::fprintf(stderr,
                       "epoch %d: train loss %s (cls %s, rec*alpha %s, triplet %s) acc %s | val loss %s acc %s | "
                       "%.0f samples/s, waiting for data %.1f%%\n",
                       r.epoch, num(r.train_loss).c_str(), num(r.train_classification).c_str(),
                       num(r.train_reconstruction).c_str(), num(r.train_triplet).c_str(), pct(r.train_accuracy).c_str(),
                       num(r.val_loss).c_str(), pct(r.val_accuracy).c_str(), r.samples_per_second,
                       100.0 * r.data_wait_fraction);
        };
        cb.semantic_epoch_end = [&](const trainer::SemanticMetrics& r) {
          if (r.epoch == cfg.semantic.epochs || common.verbose)
            std::fprintf(stderr, "semantic head epoch %d: train acc %s, val acc %s\n", r.epoch,
                         pct(r.train_accuracy).c_str(), pct(r.val_accuracy).c_str());
        };
        cb.message = [](const std::string& m) { std::fprintf(stderr, "segmap-train: %s\n", m.c_str()); };
      }

      const auto summary = trainer::train(cfg, data, val.get(), out_dir, resume, cb, app::to_yaml(cfg), cluster.get());
      if (!writer) return 0;
      if (summary.resumed_after_epoch > 0)
        std::printf("resumed after epoch %d\n", summary.resumed_after_epoch);
      std::printf("training samples: %zu, validation samples: %zu, classes: %d\n", summary.train_samples,
                  summary.val_samples, data.num_classes);
      if (!summary.epochs.empty()) {
        const auto& l = summary.epochs.back();
        std::printf("final epoch %d: train acc %s, val acc %s, val loss %s\n", l.epoch, pct(l.train_accuracy).c_str(),
                    pct(l.val_accuracy).c_str(), num(l.val_loss).c_str());
      }
      if (!summary.semantic.empty()) {
        const auto& s = summary.semantic.back();
        std::printf("semantic head: train acc %s, val acc %s\n", pct(s.train_accuracy).c_str(),
                    pct(s.val_accuracy).c_str());
      }
      std::printf("model: %s\n", summary.model_path.c_str());
      if (!no_plot && !summary.epochs.empty()) plot(out_dir, argv[0]);
      return 0;
    } catch (const trainer::DistributedError&) {
      throw;  // another rank's failure, already named
    } catch (const std::exception& e) {
      if (!cluster) throw;
      trainer::report_failure(*cluster, e.what());
      throw Error("rank " + std::to_string(launch.rank) + ": " + e.what());
    }
  });
}
