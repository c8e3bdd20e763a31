// Data-parallel segmap-train (c10d + Gloo): the oracle (2 ranks of batch 32 against an in-process twin
// that averages the gradients of the two halves of each batch of 64), faults, resume, launch conventions.

#include "torch_catch.hpp"  // first: see there

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <thread>

#include <torch/csrc/jit/runtime/graph_executor.h>
#include <torch/torch.h>

#include "segmap/app/yaml_config.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/trainer/augmentation.hpp"
#include "segmap/trainer/batches.hpp"
#include "segmap/trainer/distributed.hpp"
#include "segmap/trainer/local_launcher.hpp"
#include "segmap/trainer/losses.hpp"
#include "segmap/trainer/model.hpp"
#include "segmap/trainer/training.hpp"
#include "synthetic.hpp"
#include "test_support.hpp"
#include "tiny_config.hpp"

using namespace segmap;
namespace fs = std::filesystem;

namespace {

// Classification + reconstruction, every sample decoded, dropout off (the ranks draw their own masks),
// augmentation on (seeded by the position in the global batch, so the twin sees the same samples).
trainer::TrainConfig oracle_config() {
  auto c = test::tiny_config();
  c.model.dropout = 0.0;
  c.model.classifier_dropout = 0.0;
  c.batch_size = 64;  // global
  c.epochs = 2;
  c.threads = 1;
  c.loader_threads = 1;
  c.eval_batch_size = 4;  // several validation chunks, so that both ranks validate some
  c.seed = 5;
  return c;
}

double max_relative_difference(const torch::jit::Module& a, const torch::jit::Module& b) {
  double worst = 0;
  std::map<std::string, at::Tensor> tb;
  for (const auto& p : b.named_parameters(false)) tb[p.name] = p.value;
  for (const auto& p : b.named_buffers(false)) tb[p.name] = p.value;
  auto cmp = [&](const std::string& name, const at::Tensor& x) {
    REQUIRE(tb.count(name) == 1);
    const at::Tensor y = tb[name];
    const double scale = std::max(y.abs().max().item<double>(), 1e-12);
    worst = std::max(worst, (x - y).abs().max().item<double>() / scale);
  };
  for (const auto& p : a.named_parameters(false)) cmp(p.name, p.value);
  for (const auto& p : a.named_buffers(false)) cmp(p.name, p.value);
  return worst;
}

struct Twin {
  torch::jit::Module model;
  double val_loss = 0, val_accuracy = 0;
};

// The slow, obvious twin of `parts` ranks: each step's global batch (the single-process plan and
// augmentation at the global batch size) is cut into `parts` equal slices; each slice runs forward
// and backward from the same weights and batch-norm statistics (batch norm per slice, as per rank);
// the gradients and the slices' running statistics are averaged; one Adam step. parts = 1 is plain
// single-process training.
Twin train_twin(const trainer::TrainConfig& cfg, const dataset::SegmentDataset& data, int parts) {
  torch::jit::GraphOptimizerEnabledGuard plain_interpreter(false);
  at::set_num_threads(1);
  Twin t;
  t.model = trainer::build_model(cfg, data.num_classes);
  auto& m = t.model;
  auto params = trainer::descriptor_parameters(m);
  torch::optim::Adam opt(params, torch::optim::AdamOptions(cfg.learning_rate));
  std::vector<at::Tensor> buffers;
  for (const auto& b : m.named_buffers(false)) buffers.push_back(b.value);
  const auto train_obs = trainer::labelled_observations(data, dataset::Split::kTrain);
  const auto& pre = cfg.preprocessing;
  const double w = 1.0 / parts;
  auto loss_of = [&](const at::Tensor& x, const at::Tensor& sc, const at::Tensor& labels) {
    const at::Tensor d = trainer::encode(m, x, sc);
    at::Tensor loss = at::zeros({}, at::kFloat);
    loss = loss + cfg.loss.classification_weight *
                      trainer::classification_loss(trainer::call(m, "class_logits", d), labels, 0.0);
    const double n = static_cast<double>(x.size(0));
    const at::Tensor lr =
        (at::zeros({}, at::kFloat) +
         trainer::weighted_bce_with_logits(trainer::call(m, "decode_logits", d), x, cfg.loss.bce_gamma) * n) /
        n;
    return loss + cfg.loss.reconstruction_weight * lr;
  };
  for (int e = 1; e <= cfg.epochs; ++e) {
    const auto e64 = static_cast<std::uint64_t>(e);
    const auto plan = trainer::plan_epoch(data, train_obs, cfg, e64);
    m.train(true);
    for (std::size_t bi = 0; bi < plan.size(); ++bi) {
      trainer::Batch full;
      trainer::build_batch(data, plan[bi], pre, &cfg.augmentation,
                           trainer::mix_seed(trainer::mix_seed(cfg.seed, e64, 0xa06), bi), full);
      const auto n = static_cast<int64_t>(full.size);
      REQUIRE(n % parts == 0);
      const at::Tensor x = trainer::voxels_tensor(full, pre), sc = trainer::scales_tensor(full);
      const at::Tensor labels = at::from_blob(full.labels.data(), {n}, at::kLong);
      std::vector<at::Tensor> snapshot;
      for (const auto& b : buffers) snapshot.push_back(b.clone());
      std::vector<at::Tensor> grad_sum(params.size()), buf_sum(buffers.size());
      for (int p = 0; p < parts; ++p) {
        {
          at::NoGradGuard ng;
          for (std::size_t i = 0; i < buffers.size(); ++i) buffers[i].copy_(snapshot[i]);
        }
        const int64_t lo = n / parts * p, len = n / parts;
        const at::Tensor loss =
            loss_of(x.narrow(0, lo, len), sc.narrow(0, lo, len), labels.narrow(0, lo, len));
        opt.zero_grad();
        loss.backward();
        for (std::size_t i = 0; i < params.size(); ++i) {
          const at::Tensor g = params[i].grad().detach() * w;
          grad_sum[i] = p == 0 ? g : grad_sum[i] + g;
        }
        for (std::size_t i = 0; i < buffers.size(); ++i) {
          const at::Tensor v = buffers[i].detach() * w;
          buf_sum[i] = p == 0 ? v : buf_sum[i] + v;
        }
      }
      {
        at::NoGradGuard ng;
        for (std::size_t i = 0; i < params.size(); ++i) params[i].mutable_grad().copy_(grad_sum[i]);
        for (std::size_t i = 0; i < buffers.size(); ++i) buffers[i].copy_(buf_sum[i]);
      }
      opt.step();
    }
  }
  // Validation of the final model, as the trainer does: eval mode, chunks, mean over the samples.
  m.train(false);
  at::NoGradGuard ng;
  const auto val_obs = trainer::labelled_observations(data, dataset::Split::kValidation);
  double loss_sum = 0;
  std::size_t correct = 0;
  for (const auto& c : trainer::chunk(val_obs, static_cast<std::size_t>(cfg.eval_batch_size))) {
    trainer::Batch b;
    trainer::build_batch(data, c, pre, nullptr, 0, b);
    const auto n = static_cast<int64_t>(b.size);
    const at::Tensor x = trainer::voxels_tensor(b, pre), sc = trainer::scales_tensor(b);
    const at::Tensor labels = at::from_blob(b.labels.data(), {n}, at::kLong);
    loss_sum += loss_of(x, sc, labels).item<double>() * static_cast<double>(n);
    const at::Tensor d = trainer::encode(m, x, sc);
    correct += static_cast<std::size_t>(
        (trainer::call(m, "class_logits", d).argmax(1) == labels).sum().item<int64_t>());
  }
  t.val_loss = loss_sum / static_cast<double>(val_obs.size());
  t.val_accuracy = static_cast<double>(correct) / static_cast<double>(val_obs.size());
  return t;
}

std::string train_cmd(const test::TempDir& dir, const std::string& out, const std::string& extra,
                      const std::string& data = "train.h5") {
  return test::app_path("segmap-train") + " --config " + (dir / "cfg.yaml").string() + " --data " +
         (dir / data).string() + " --out " + (dir / out).string() + " --no-plot --quiet " + extra;
}

trainer::EpochMetrics last_row(const fs::path& run) {
  const auto rows = trainer::parse_metrics_csv(io::read_file(run / "metrics.csv"));
  REQUIRE(!rows.empty());
  return rows.back();
}

}  // namespace

TEST_CASE(
    "distributed oracle: 2 ranks of batch 32 train the weights of one batch of 64 with per-half gradients "
    "averaged",
    "[trainer][distributed][e2e]") {
  test::TempDir dir("segmap-dist-oracle");
  const auto cfg = oracle_config();
  dataset::write_hdf5(dir / "train.h5", test::synthetic_dataset(8, 16, 2));  // 128 training samples: 2 steps
  const auto data = dataset::read_hdf5(dir / "train.h5");
  auto cfg32 = cfg;
  cfg32.batch_size = 32;
  test::write_text(dir / "cfg.yaml", app::to_yaml(cfg32));

  // The twin is faithful to the trainer: with one part it is the single-process run, bit for bit.
  const Twin one = train_twin(cfg, data, 1);
  trainer::train(cfg, data, nullptr, dir / "single", false);
  const auto single = trainer::load_module(dir / "single" / "model.pt");
  const double d_single = max_relative_difference(single, one.model);
  std::printf("oracle: single process vs twin with 1 part: largest relative difference %.3g\n", d_single);
  CHECK(d_single == 0.0);

  // Overlapped all-reduces in buckets of 10 kB (several per step), and all at once after the backward pass.
  const auto r = test::run_command(train_cmd(dir, "run2", "--nproc 2 --set distributed.bucket_mb=0.01"));
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.output, Catch::Contains("global batch 64 = 2 x 32"));
  const auto r_flat =
      test::run_command(train_cmd(dir, "run2-flat", "--nproc 2 --set distributed.overlap=false"));
  INFO(r_flat.output);
  REQUIRE(r_flat.exit_code == 0);
  const Twin two = train_twin(cfg, data, 2);
  const auto dist = trainer::load_module(dir / "run2" / "model.pt");
  const double d = max_relative_difference(dist, two.model);
  const double d_flat =
      max_relative_difference(trainer::load_module(dir / "run2-flat" / "model.pt"), two.model);
  std::printf(
      "oracle: 2 ranks x 32 vs twin (64 in 2 halves), %d steps: largest relative difference %.3g "
      "(overlapped buckets), %.3g (after the backward pass)\n",
      2 * cfg.epochs, d, d_flat);
  CHECK(d <= 1e-5);
  CHECK(d_flat <= 1e-5);
  // Per-rank batch norm is the one difference to the single batch of 64 (as in PyTorch's DDP without
  // SyncBatchNorm). Adam's normalised steps make it large relative to tensors that start at zero.
  const double d_bn = max_relative_difference(dist, single);
  std::printf("oracle: 2 ranks x 32 vs single process x 64 (batch norm over 32 vs 64): %.3g\n", d_bn);
  CHECK(d_bn > 0.0);

  // Validation is sharded over the ranks and reduced: the same figures as validating the model in one
  // process.
  const auto row = last_row(dir / "run2");
  CHECK(row.val_loss == Approx(two.val_loss).epsilon(1e-5));
  CHECK(row.val_accuracy == Approx(two.val_accuracy).margin(1e-12));
  // The checkpoint records the world size and the global batch (resume checks them).
  CHECK(fs::exists(dir / "run2" / "checkpoints" / "epoch-0002" / "world.txt"));
  CHECK_THAT(io::read_file(dir / "run2" / "checkpoints" / "epoch-0002" / "world.txt"),
             Catch::Contains("world_size 2") && Catch::Contains("global_batch_size 64"));
}

namespace {

// Two ranks started by hand (torchrun's variables) on a long run; `action` runs once rank 0 has written
// its first checkpoint, with $p0 and $p1 their pids; then the script waits for `survivor` and prints its
// exit code, the milliseconds since the action, and its log.
test::CommandResult two_ranks(const test::TempDir& dir, const std::string& action, int survivor,
                              const std::string& extra0 = "", const std::string& extra1 = "") {
  const std::string port = std::to_string(trainer::free_local_port());
  const std::string cmd = train_cmd(dir, "run", "--epochs 1000");
  const std::string script =
      "cd " + dir.path().string() + " && export WORLD_SIZE=2 MASTER_ADDR=127.0.0.1 MASTER_PORT=" + port +
      "\nRANK=0 " + cmd + " " + extra0 + " > r0.log 2>&1 & p0=$!\nRANK=1 " + cmd + " " + extra1 +
      " > r1.log 2>&1 & p1=$!\n"
      "for i in $(seq 1 1200); do [ -e run/checkpoints/last ] && break; sleep 0.05; done\n"
      "t0=$(date +%s%N)\n" +
      action + "\nwait $p" + std::to_string(survivor) +
      "; rc=$?\nt1=$(date +%s%N)\necho \"rc=$rc ms=$(( (t1 - t0) / 1000000 ))\"\n"
      "kill -9 $p0 $p1 2>/dev/null; wait 2>/dev/null\ncat r" +
      std::to_string(survivor) + ".log\n";
  test::write_text(dir / "two.sh", script);
  return test::run_command("bash " + (dir / "two.sh").string());
}

int field(const std::string& out, const std::string& name) {
  const auto p = out.find(name + "=");
  REQUIRE(p != std::string::npos);
  return std::stoi(out.substr(p + name.size() + 1));
}

void write_fault_config(const test::TempDir& dir, double timeout_s) {
  auto c = oracle_config();
  c.batch_size = 16;
  c.distributed.timeout_s = timeout_s;
  test::write_text(dir / "cfg.yaml", app::to_yaml(c));
  dataset::write_hdf5(dir / "train.h5", test::synthetic_dataset(8, 8, 1));
}

}  // namespace

TEST_CASE("distributed faults: a killed or frozen rank stops the other within the timeout, naming it",
          "[trainer][distributed][e2e]") {
  test::TempDir dir("segmap-dist-fault");
  const double timeout_s = 3;
  write_fault_config(dir, timeout_s);
  SECTION("rank 1 killed") {
    const auto r = two_ranks(dir, "kill -9 $p1", 0);
    INFO(r.output);
    CHECK(field(r.output, "rc") == 1);
    CHECK(field(r.output, "ms") < 1000 * (timeout_s + 6));
    CHECK_THAT(r.output, Catch::Contains("rank 1 stopped responding"));
  }
  SECTION("rank 0 killed") {
    const auto r = two_ranks(dir, "kill -9 $p0", 1);
    INFO(r.output);
    CHECK(field(r.output, "rc") == 1);
    CHECK(field(r.output, "ms") < 1000 * (timeout_s + 6));
    CHECK_THAT(r.output, Catch::Contains("rank 0 is gone"));
  }
  SECTION("rank 0 frozen (SIGSTOP): its store never answers, and rank 1 still exits") {
    const auto r = two_ranks(dir, "kill -STOP $p0", 1);
    INFO(r.output);
    CHECK(field(r.output, "rc") == 1);
    CHECK(field(r.output, "ms") < 1000 * (timeout_s + 10));
    CHECK_THAT(r.output, Catch::Contains("rank 0 is gone"));
  }
  SECTION("rank 1 frozen (SIGSTOP): the collective times out") {
    const auto r = two_ranks(dir, "kill -STOP $p1", 0);
    INFO(r.output);
    CHECK(field(r.output, "rc") == 1);
    CHECK(field(r.output, "ms") < 1000 * (timeout_s + 6));
    CHECK_THAT(r.output, Catch::Contains("rank 1 stopped responding"));
  }
}

TEST_CASE("distributed rendezvous: a rank that cannot connect or is missing fails within the timeout",
          "[trainer][distributed][e2e]") {
  test::TempDir dir("segmap-dist-join");
  write_fault_config(dir, 2);
  const std::string port = std::to_string(trainer::free_local_port());
  const auto t0 = std::chrono::steady_clock::now();
  auto r = test::run_command("RANK=1 WORLD_SIZE=2 MASTER_PORT=" + port + " " + train_cmd(dir, "run", ""));
  INFO(r.output);
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output,
             Catch::Contains("rank 1 of 2 cannot reach rank 0's rendezvous store at 127.0.0.1:" + port));
  r = test::run_command(train_cmd(dir, "run", "--rank 0 --world-size 3 --master 127.0.0.1:" + port));
  INFO(r.output);
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Catch::Contains("ranks 1, 2 did not join within 2 s"));
  CHECK(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < 15);
}

TEST_CASE(
    "distributed data check: ranks must read identical files, and a rank's own error reaches the others",
    "[trainer][distributed][e2e]") {
  test::TempDir dir("segmap-dist-hash");
  write_fault_config(dir, 10);
  dataset::write_hdf5(dir / "other.h5", test::synthetic_dataset(8, 8, 1, 2));
  const std::string port = std::to_string(trainer::free_local_port());
  const std::string env = "WORLD_SIZE=2 MASTER_PORT=" + port;
  auto both = [&](const std::string& extra1, const std::string& data1, const std::string& out1 = "run") {
    const std::string script = "cd " + dir.path().string() + "\nRANK=0 " + env + " " +
                               train_cmd(dir, "run", "") + " > r0.log 2>&1 & p0=$!\nRANK=1 " + env + " " +
                               train_cmd(dir, out1, extra1, data1) +
                               " > r1.log 2>&1\necho rc1=$?\nwait $p0\necho rc0=$?\ncat r0.log r1.log\n";
    test::write_text(dir / "both.sh", script);
    return test::run_command("bash " + (dir / "both.sh").string());
  };
  auto r = both("", "other.h5");
  INFO(r.output);
  CHECK(field(r.output, "rc0") == 1);
  CHECK(field(r.output, "rc1") == 1);
  CHECK_THAT(r.output, Catch::Contains("the --data file of rank 1 differs from rank 0's"));
  r = both("--val " + (dir / "missing.h5").string(), "train.h5");
  INFO(r.output);
  CHECK(field(r.output, "rc0") == 1);
  CHECK(field(r.output, "rc1") == 1);
  CHECK_THAT(r.output, Catch::Contains("rank 1 failed: ") && Catch::Contains("missing.h5"));
  // Identical files train; rank 0 alone writes (rank 1's --out stays empty) and prints.
  r = both("", "train.h5", "run-rank1");
  INFO(r.output);
  CHECK(field(r.output, "rc0") == 0);
  CHECK(field(r.output, "rc1") == 0);
  CHECK(fs::exists(dir / "run" / "model.pt"));
  CHECK(fs::exists(dir / "run" / "metrics.csv"));
  CHECK(!fs::exists(dir / "run-rank1"));
  CHECK(io::read_file(dir / "r1.log").empty());
}

TEST_CASE("distributed launch conventions: flags, torchrun's and SLURM's variables",
          "[trainer][distributed][e2e]") {
  auto env_of = [](std::map<std::string, std::string> m) {
    return [m](const char* k) -> const char* {
      auto it = m.find(k);
      return it == m.end() ? nullptr : it->second.c_str();
    };
  };
  trainer::LaunchFlags none;
  auto l = trainer::resolve_launch(none, env_of({}));
  CHECK(l.world_size == 1);
  l = trainer::resolve_launch(none, env_of({{"RANK", "1"},
                                            {"WORLD_SIZE", "4"},
                                            {"LOCAL_RANK", "1"},
                                            {"MASTER_ADDR", "10.0.0.1"},
                                            {"MASTER_PORT", "1234"}}));
  CHECK((l.rank == 1 && l.world_size == 4 && l.local_rank == 1 && l.master_addr == "10.0.0.1" &&
         l.master_port == 1234));
  l = trainer::resolve_launch(
      none,
      env_of(
          {{"SLURM_PROCID", "3"}, {"SLURM_NTASKS", "8"}, {"SLURM_LOCALID", "1"}, {"MASTER_ADDR", "node01"}}));
  CHECK((l.rank == 3 && l.world_size == 8 && l.local_rank == 1 && l.master_addr == "node01" &&
         l.master_port == 29500));
  CHECK_THROWS_WITH(trainer::resolve_launch(none, env_of({{"SLURM_PROCID", "3"}, {"SLURM_NTASKS", "8"}})),
                    Catch::Contains("MASTER_ADDR"));
  trainer::LaunchFlags flags;
  flags.rank = 2;
  flags.world_size = 3;
  flags.master = "host:4321";
  l = trainer::resolve_launch(flags, env_of({{"RANK", "0"}, {"WORLD_SIZE", "2"}}));
  CHECK((l.rank == 2 && l.world_size == 3 && l.master_addr == "host" && l.master_port == 4321));
  CHECK_THROWS_WITH(trainer::resolve_launch(none, env_of({{"RANK", "2"}, {"WORLD_SIZE", "2"}})),
                    Catch::Contains("rank 2 is outside 0..1"));
  CHECK_THROWS_WITH(trainer::resolve_launch(none, env_of({{"RANK", "x"}, {"WORLD_SIZE", "2"}})),
                    Catch::Contains("RANK is 'x'"));
  CHECK_THROWS_WITH(trainer::resolve_launch(none, env_of({{"RANK", "0"}})), Catch::Contains("WORLD_SIZE"));
  flags.master = "nohostport";
  CHECK_THROWS_WITH(trainer::resolve_launch(flags, env_of({})), Catch::Contains("not HOST:PORT"));
  trainer::LaunchFlags half;
  half.rank = 0;
  CHECK_THROWS_WITH(trainer::resolve_launch(half, env_of({})), Catch::Contains("--rank and --world-size"));

  // The app's flags: errors name the problem, exit 1 (CLI11's range checks: 2).
  const std::string base = test::app_path("segmap-train") + " --data none.h5 --out none ";
  auto r = test::run_command(base + "--nproc 2 --rank 0 --world-size 2");
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Catch::Contains("--nproc starts its own ranks"));
  r = test::run_command(base + "--nproc 0");
  CHECK(r.exit_code != 0);
  CHECK_THAT(r.output, Catch::Contains("--nproc"));
  r = test::run_command(base + "--rank 3 --world-size 2");
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Catch::Contains("rank 3 is outside 0..1"));
  r = test::run_command(base + "--set distributed.timeout=3 --print-config");
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Catch::Contains("timeout_s"));
}

TEST_CASE(
    "distributed resume: a run stopped by SIGTERM (forwarded by --nproc) and resumed equals an uninterrupted "
    "one",
    "[trainer][distributed][e2e]") {
  test::TempDir dir("segmap-dist-resume");
  auto c = oracle_config();
  c.batch_size = 16;  // per rank: 4 global steps per epoch
  c.epochs = 3;
  c.model.dropout = 0.2;  // dropout on: each rank's masks must be reproduced too
  test::write_text(dir / "cfg.yaml", app::to_yaml(c));
  dataset::write_hdf5(dir / "train.h5", test::synthetic_dataset(8, 16, 2));

  auto r = test::run_command(train_cmd(dir, "full", "--nproc 2"));
  INFO(r.output);
  REQUIRE(r.exit_code == 0);

  const std::string script =
      "cd " + dir.path().string() + "\n" + train_cmd(dir, "part", "--nproc 2") +
      " > part.log 2>&1 & p=$!\n"
      "for i in $(seq 1 1200); do [ -e part/checkpoints/last ] && break; sleep 0.02; done\n"
      "kill -TERM $p\nwait $p\necho rc=$?\ncat part.log\n";
  test::write_text(dir / "stop.sh", script);
  r = test::run_command("bash " + (dir / "stop.sh").string());
  INFO(r.output);
  CHECK(field(r.output, "rc") == 1);
  CHECK_THAT(r.output, Catch::Contains("rank 0 was killed by signal 15"));
  const int stopped_after = last_row(dir / "part").epoch;
  std::printf("distributed resume: stopped after epoch %d of %d\n", stopped_after, c.epochs);

  // A different global batch is refused (and leaves the run as it was); the same one resumes.
  r = test::run_command(train_cmd(dir, "part", "--nproc 2 --resume --batch-size 8"));
  INFO(r.output);
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Catch::Contains("global batch of 32 (2 rank(s) x 16); this run's is 16 (2 x 8)") &&
                           Catch::Contains("--batch-size 16"));
  r = test::run_command(train_cmd(dir, "part", "--nproc 2 --resume"));
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.output, Catch::Contains("resumed after epoch " + std::to_string(stopped_after)));

  const double d = max_relative_difference(trainer::load_module(dir / "part" / "model.pt"),
                                           trainer::load_module(dir / "full" / "model.pt"));
  std::printf("distributed resume: largest relative difference to the uninterrupted run %.3g\n", d);
  CHECK(d == 0.0);
  // Another world size at the same global batch continues: here one process at 32 after 2 ranks x 16.
  r = test::run_command(
      train_cmd(dir, "full", "--resume --batch-size 32 --epochs " + std::to_string(c.epochs + 1)));
  INFO(r.output);
  CHECK(r.exit_code == 0);
  CHECK_THAT(r.output,
             Catch::Contains("resuming a 2-rank run on 1 rank(s) with the same global batch of 32"));
  CHECK(last_row(dir / "full").epoch == c.epochs + 1);

  const auto a = trainer::parse_metrics_csv(io::read_file(dir / "part" / "metrics.csv"));
  const auto b = trainer::parse_metrics_csv(io::read_file(dir / "full" / "metrics.csv"));
  REQUIRE(a.size() + 1 == b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    CHECK(a[i].train_loss == b[i].train_loss);
    CHECK(a[i].val_loss == b[i].val_loss);
    CHECK(a[i].learning_rate == b[i].learning_rate);
  }
}
