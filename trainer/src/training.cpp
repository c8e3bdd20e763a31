#include "segmap/trainer/training.hpp"

#include <algorithm>
#include <chrono>
#include <ctime>
#include <cmath>
#include <limits>
#include <random>
#include <sstream>

#include <ATen/autocast_mode.h>
#include <torch/csrc/jit/runtime/graph_executor.h>
#include <torch/torch.h>

#include "segmap/common/allocator.hpp"
#include "segmap/common/error.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/trainer/augmentation.hpp"
#include "segmap/trainer/batches.hpp"
#include "segmap/trainer/losses.hpp"
#include "segmap/trainer/model.hpp"
#include "segmap/trainer/schedule.hpp"
#include "cluster.hpp"
#include "training_internal.hpp"

namespace fs = std::filesystem;

namespace segmap::trainer {

void check_train_config(const TrainConfig& cfg) {
  description::check_preprocessing(cfg.preprocessing);
  check_augmentation_config(cfg.augmentation);
  const auto& l = cfg.loss;
  if (cfg.epochs > 0 && l.classification_weight <= 0 && l.reconstruction_weight <= 0 && l.triplet_weight <= 0)
    throw ConfigError("every loss weight is 0 (loss.classification_weight, loss.reconstruction_weight, "
                      "loss.triplet_weight): nothing to train");
  if (cfg.epochs == 0 && cfg.init_model.empty())
    throw ConfigError("epochs is 0 and init_model is empty: give the trained model whose descriptor the semantic "
                      "head should use (--set init_model=RUN/model.pt) or train the descriptor (epochs > 0)");
  if (cfg.sampler == "classes" && cfg.batch_size < 2 * cfg.samples_per_class)
    throw ConfigError("sampler: classes needs batch_size >= 2 * samples_per_class (at least two classes per batch)");
  if (l.triplet_weight > 0 && cfg.sampler != "classes")
    throw ConfigError("loss.triplet_weight > 0 needs sampler: classes (batches with several observations per class)");
}

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// CPU autocast to bfloat16 for the scope's forward pass (the backward pass follows the forward's types).
class Bf16Autocast {
 public:
  explicit Bf16Autocast(bool on) : on_(on) {
    if (!on_) return;
    at::autocast::set_autocast_cpu_dtype(at::kBFloat16);
    at::autocast::set_cpu_enabled(true);
  }
  ~Bf16Autocast() {
    if (!on_) return;
    at::autocast::set_cpu_enabled(false);
    at::autocast::clear_cache();
  }
  Bf16Autocast(const Bf16Autocast&) = delete;
  Bf16Autocast& operator=(const Bf16Autocast&) = delete;

 private:
  bool on_;
};

void set_learning_rate(torch::optim::Adam& opt, double lr) {
  for (auto& g : opt.param_groups()) static_cast<torch::optim::AdamOptions&>(g.options()).lr(lr);
}

// The graph executor's optimisations are not needed to train (the work is in the ATen kernels);
// the plain interpreter is simpler to reason about for exact reproducibility.

struct Sums {
  double loss = 0, cls = 0, rec = 0, tri = 0;
  std::size_t samples = 0, correct = 0, labelled = 0;
  bool has_cls = false, has_rec = false, has_tri = false;
};

// Forward pass and loss of one batch; accumulates metrics. `training`: the training-only options
// (label smoothing, decoding a part of the batch) apply.
at::Tensor batch_loss(torch::jit::Module& m, Batch& b, const TrainConfig& cfg, int num_classes, Sums& s,
                      bool training, TripletMemory* memory = nullptr) {
  const auto& l = cfg.loss;
  const at::Tensor x = voxels_tensor(b, cfg.preprocessing), sc = scales_tensor(b);
  at::Tensor labels = at::from_blob(b.labels.data(), {static_cast<int64_t>(b.size)}, at::kLong);
  labels = at::where(labels < num_classes, labels, at::full_like(labels, -1));
  const Bf16Autocast autocast(training && cfg.bf16_autocast);
  const at::Tensor d = encode(m, x, sc);
  at::Tensor loss = at::zeros({}, at::kFloat);
  const double n = static_cast<double>(b.size);
  if (l.classification_weight > 0 && num_classes > 0) {
    const at::Tensor logits = call(m, "class_logits", d).to(at::kFloat);
    const at::Tensor lc = classification_loss(logits, labels, training ? l.label_smoothing : 0.0);
    loss = loss + l.classification_weight * lc;
    const at::Tensor valid = labels >= 0;
    s.correct += static_cast<std::size_t>((logits.argmax(1) == labels).logical_and(valid).sum().item<int64_t>());
    s.labelled += static_cast<std::size_t>(valid.sum().item<int64_t>());
    s.cls += lc.item<double>() * n;
    s.has_cls = true;
  }
  if (l.reconstruction_weight > 0) {
    const auto bs = static_cast<int64_t>(b.size);
    const auto n_dec = training ? std::min<int64_t>(bs, static_cast<int64_t>(std::ceil(l.reconstruction_fraction *
                                                                                   static_cast<double>(bs))))
                                : bs;
    // Decode n_dec samples spread evenly over the batch (the classes sampler puts a class's samples next to
    // each other: a spread subset covers the most classes). The decoder runs in passes of at most
    // decoder_batch samples: the same loss (a mean over all decoded cells), but LibTorch's 3-D transposed
    // convolutions are disproportionately slow on large batches.
    at::Tensor dd = d, xx = x;
    if (n_dec < bs) {
      std::vector<int64_t> rows(static_cast<std::size_t>(n_dec));
      for (int64_t j = 0; j < n_dec; ++j) rows[static_cast<std::size_t>(j)] = j * bs / n_dec;
      const at::Tensor idx = at::tensor(rows, at::kLong);
      dd = d.index_select(0, idx);
      xx = x.index_select(0, idx);
    }
    const int64_t pass = cfg.decoder_batch > 0 ? cfg.decoder_batch : n_dec;
    at::Tensor lr_sum = at::zeros({}, at::kFloat);
    for (int64_t i0 = 0; i0 < n_dec; i0 += pass) {
      const int64_t np = std::min(pass, n_dec - i0);
      const at::Tensor logits = call(m, "decode_logits", dd.narrow(0, i0, np)).to(at::kFloat);
      lr_sum = lr_sum + weighted_bce_with_logits(logits, xx.narrow(0, i0, np), l.bce_gamma) * static_cast<double>(np);
    }
    const at::Tensor lr = lr_sum / static_cast<double>(n_dec);
    loss = loss + l.reconstruction_weight * lr;
    s.rec += l.reconstruction_weight * lr.item<double>() * n;
    s.has_rec = true;
  }
  if (l.triplet_weight > 0) {
    const at::Tensor df = d.to(at::kFloat);
    const at::Tensor lt = memory && memory->size() > 0
                              ? batch_hard_triplet_loss(df, labels, l.triplet_margin, memory->descriptors(), memory->labels())
                              : batch_hard_triplet_loss(df, labels, l.triplet_margin);
    if (memory) memory->push(df, labels);
    loss = loss + l.triplet_weight * lt;
    s.tri += lt.item<double>() * n;
    s.has_tri = true;
  }
  s.loss += loss.item<double>() * n;
  s.samples += b.size;
  return loss;
}

void finish(const Sums& s, double& loss, double& cls, double& rec, double& tri, double& acc) {
  const double n = s.samples ? static_cast<double>(s.samples) : kNaN;
  loss = s.samples ? s.loss / n : kNaN;
  cls = s.has_cls ? s.cls / n : kNaN;
  rec = s.has_rec ? s.rec / n : kNaN;
  tri = s.has_tri ? s.tri / n : kNaN;
  acc = s.has_cls && s.labelled ? static_cast<double>(s.correct) / static_cast<double>(s.labelled) : kNaN;
}

std::vector<std::uint32_t> all_labelled(const dataset::SegmentDataset& data) {
  std::vector<std::uint32_t> out;
  for (std::size_t i = 0; i < data.observations.size(); ++i)
    if (data.observations[i].class_id >= 0 && !data.observations[i].points.empty())
      out.push_back(static_cast<std::uint32_t>(i));
  return out;
}

// --- checkpoints: checkpoints/epoch-NNNN/{model.pt,optimizer.pt,metrics.csv}, checkpoints/last ---

std::string epoch_dir_name(int epoch) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "epoch-%04d", epoch);
  return buf;
}

// --- distributed runs (the single-process path never calls these) ---

// Sums over the ranks of the metrics' numerators and counts.
void reduce(Cluster& c, Sums& s) {
  std::vector<double> v{s.loss, s.cls, s.rec, s.tri, static_cast<double>(s.samples), static_cast<double>(s.correct),
                        static_cast<double>(s.labelled)};
  c.allreduce_sum(v);
  s.loss = v[0], s.cls = v[1], s.rec = v[2], s.tri = v[3];
  s.samples = static_cast<std::size_t>(v[4]), s.correct = static_cast<std::size_t>(v[5]);
  s.labelled = static_cast<std::size_t>(v[6]);
}

// FNV-1a over the bytes of every parameter and buffer: ranks that hold the same weights agree.
std::int64_t weights_hash(const torch::jit::Module& m) {
  std::uint64_t h = io::kFnv1a64Basis;
  auto add = [&](const at::Tensor& t) {
    const at::Tensor c = t.detach().contiguous();
    h = io::fnv1a64(c.data_ptr(), static_cast<std::size_t>(c.numel()) * c.element_size(), h);
  };
  for (const auto& p : m.named_parameters(false)) add(p.value);
  for (const auto& b : m.named_buffers(false)) add(b.value);
  return static_cast<std::int64_t>(h);
}

// A last global batch too small to give every rank 2 samples (batch norm needs them) joins the one before.
void fold_small_last_batch(std::vector<std::vector<std::uint32_t>>& plan, int world) {
  const std::size_t min = 2 * static_cast<std::size_t>(world);
  if (plan.size() > 1 && plan.back().size() < min) {
    auto& prev = plan[plan.size() - 2];
    prev.insert(prev.end(), plan.back().begin(), plan.back().end());
    plan.pop_back();
  }
  if (!plan.empty() && plan.back().size() < min)
    throw InputError("an epoch has " + std::to_string(plan.back().size()) + " training samples: " +
                     std::to_string(world) + " ranks need at least " + std::to_string(min));
}

// The checkpoint's record of the batch it was trained with: a resumed run must keep the global batch.
std::string world_record(int world, int global_batch) {
  return "world_size " + std::to_string(world) + "\nglobal_batch_size " + std::to_string(global_batch) + "\n";
}

void write_checkpoint(const fs::path& out_dir, int epoch, torch::jit::Module& m, torch::optim::Adam& opt,
                      const std::vector<EpochMetrics>& rows, const std::string& world) {
  const fs::path root = out_dir / "checkpoints";
  const fs::path final_dir = root / epoch_dir_name(epoch);
  const fs::path tmp = io::temporary_path_for(final_dir);
  std::error_code ec;
  fs::remove_all(tmp, ec);
  fs::create_directories(tmp, ec);
  if (ec) throw OutputError(tmp.string() + ": cannot create the checkpoint folder: " + ec.message());
  try {
    m.save((tmp / "model.pt").string());
    torch::save(opt, (tmp / "optimizer.pt").string());
  } catch (const c10::Error& e) {
    fs::remove_all(tmp, ec);
    const std::string why = io::write_failure_hint(final_dir);
    throw OutputError(final_dir.string() + ": cannot write the checkpoint: " + (why.empty() ? "" : why + ": ") +
                      e.what_without_backtrace());
  }
  io::write_file_atomic(tmp / "metrics.csv", metrics_csv(rows));
  io::write_file_atomic(tmp / "world.txt", world);
  fs::remove_all(final_dir, ec);
  io::rename_into_place(tmp, final_dir, "checkpoint folder");
  io::write_file_atomic(root / "last", epoch_dir_name(epoch) + "\n");
  // Keep only the newest checkpoint: older ones are complete but redundant.
  for (const auto& e : fs::directory_iterator(root, ec))
    if (e.is_directory() && e.path().filename().string().rfind("epoch-", 0) == 0 &&
        e.path().filename() != final_dir.filename())
      fs::remove_all(e.path(), ec);
}

}  // namespace

TrainSummary train(const TrainConfig& cfg, const dataset::SegmentDataset& data, const dataset::SegmentDataset* val,
                   const fs::path& out_dir, bool resume, const TrainCallbacks& cb, const std::string& config_yaml,
                   Cluster* cluster) {
  check_train_config(cfg);
  tune_allocator_for_tensors();
  torch::jit::GraphOptimizerEnabledGuard plain_interpreter(false);
  at::set_num_threads(cfg.threads);
  // A distributed run: every rank trains on its share of each global batch of world x batch_size; rank 0
  // (the writer) alone writes files. cl == nullptr is the single-process run, unchanged.
  Cluster* const cl = cluster && cluster->size() > 1 ? cluster : nullptr;
  const int world = cl ? cl->size() : 1, rank = cl ? cl->rank() : 0;
  const bool writer = rank == 0;
  TrainConfig global_cfg = cfg;
  global_cfg.batch_size = cfg.batch_size * world;
  std::error_code ec;
  if (writer) {
    fs::create_directories(out_dir, ec);
    if (ec) throw OutputError(out_dir.string() + ": cannot create the output folder: " + ec.message());
    // A resumed run writes its config only once its checkpoint has been accepted (below): a rejected
    // --resume leaves the run's config.yaml as it was.
    if (!config_yaml.empty() && !resume) io::write_file_atomic(out_dir / "config.yaml", config_yaml);
  }

  TrainSummary summary;
  const int num_classes = data.num_classes;
  const auto train_obs = labelled_observations(data, dataset::Split::kTrain);
  const dataset::SegmentDataset& val_data = val ? *val : data;
  auto val_obs = val ? all_labelled(*val) : labelled_observations(data, dataset::Split::kValidation);
  if (cfg.max_val_samples > 0 && val_obs.size() > static_cast<std::size_t>(cfg.max_val_samples)) {
    // A fixed subset for every epoch: shuffled once from the seed, kept in dataset order.
    std::mt19937_64 rng(mix_seed(cfg.seed, 0x7a1, 0));
    shuffle(val_obs, rng);
    val_obs.resize(static_cast<std::size_t>(cfg.max_val_samples));
    std::sort(val_obs.begin(), val_obs.end());
  }
  summary.train_samples = train_obs.size();
  summary.val_samples = val_obs.size();
  // Non-finite points would train a model with NaN weights that still exports: refuse them up front.
  const auto require_finite = [](const dataset::SegmentDataset& d, const std::vector<std::uint32_t>& obs,
                                 const char* split) {
    for (const auto i : obs) {
      const auto& o = d.observations[i];
      for (const auto& p : o.points)
        if (!p.allFinite())
          throw InputError("observation " + std::to_string(i) + " (sequence " + std::to_string(o.sequence) +
                           ", track " + std::to_string(o.track) + ", scan " + std::to_string(o.scan) + ") of the " +
                           split + " set has a NaN or infinite point: the dataset is damaged");
    }
  };
  require_finite(data, train_obs, "training");
  require_finite(val_data, val_obs, "validation");
  if (cfg.epochs > 0 && train_obs.size() < 2)
    throw InputError("the training set has " + std::to_string(train_obs.size()) +
                     " labelled observations (class_id >= 0, split train); at least 2 are needed");

  torch::jit::Module m = build_model(cfg, num_classes);
  // In a distributed run only rank 0 reads init_model: its weights are broadcast below.
  if (!cfg.init_model.empty() && writer) copy_weights(load_module(cfg.init_model), m, cfg.init_model);
  auto params = descriptor_parameters(m);
  torch::optim::Adam opt(params, torch::optim::AdamOptions(cfg.learning_rate));

  int start_epoch = 1;
  const fs::path last_file = out_dir / "checkpoints" / "last";
  if (resume && writer) {
    if (!fs::exists(last_file))
      throw InputError(last_file.string() + " not found: nothing to resume in " + out_dir.string());
    std::string name = io::read_file(last_file);
    while (!name.empty() && std::isspace(static_cast<unsigned char>(name.back()))) name.pop_back();
    const fs::path dir = out_dir / "checkpoints" / name;
    copy_weights(load_module(dir / "model.pt"), m, (dir / "model.pt").string());
    try {
      torch::load(opt, (dir / "optimizer.pt").string());
    } catch (const c10::Error& e) {
      throw InputError((dir / "optimizer.pt").string() + ": cannot read the optimizer state: " +
                       e.what_without_backtrace());
    }
    summary.epochs = parse_metrics_csv(io::read_file(dir / "metrics.csv"));
    start_epoch = summary.epochs.empty() ? 1 : summary.epochs.back().epoch + 1;
    summary.resumed_after_epoch = start_epoch - 1;
    if (fs::exists(dir / "world.txt")) {
      std::istringstream is(io::read_file(dir / "world.txt"));
      std::string k1, k2;
      int w0 = 0, g0 = 0;
      is >> k1 >> w0 >> k2 >> g0;
      if (g0 != global_cfg.batch_size)
        throw ConfigError(dir.string() + " was trained with a global batch of " + std::to_string(g0) + " (" +
                          std::to_string(w0) + " rank(s) x " + std::to_string(w0 > 0 ? g0 / w0 : 0) +
                          "); this run's is " + std::to_string(global_cfg.batch_size) + " (" + std::to_string(world) +
                          " x " + std::to_string(cfg.batch_size) + "): resume with the same global batch" +
                          (g0 % world == 0 ? " (--batch-size " + std::to_string(g0 / world) + ")" : ""));
      if (w0 != world && cb.message)
        cb.message("resuming a " + std::to_string(w0) + "-rank run on " + std::to_string(world) +
                   " rank(s) with the same global batch of " + std::to_string(g0) +
                   " (batch-norm statistics are per rank, so the steps are not bit-identical to the original's)");
    }
    if (!config_yaml.empty()) io::write_file_atomic(out_dir / "config.yaml", config_yaml);
  }
  if (cl) {
    // Rank 0's state everywhere: epoch to start at, weights and buffers, Adam's moments (after --resume).
    std::string head = std::to_string(start_epoch), adam;
    if (writer && start_epoch > 1) {
      std::ostringstream os;
      torch::save(opt, os);
      adam = os.str();
    }
    cl->broadcast_bytes(head);
    cl->broadcast_bytes(adam);
    start_epoch = std::stoi(head);
    if (!writer && !adam.empty()) {
      std::istringstream is(adam);
      torch::load(opt, is);
    }
    std::vector<at::Tensor> state;
    for (const auto& p : m.named_parameters(false)) state.push_back(p.value);
    for (const auto& b : m.named_buffers(false)) state.push_back(b.value);
    cl->broadcast(state);
  }
  // Batch-norm statistics, averaged over the ranks with the gradients. Only then held: an extra reference
  // changes how torch::jit's pickler memoises the buffers, and single-process files stay byte-identical.
  std::vector<at::Tensor> buffers;
  if (cl)
    for (const auto& b : m.named_buffers(false)) buffers.push_back(b.value);
  const bool overlap = cl && cfg.distributed.overlap;
  if (overlap) cl->watch_gradients(params);
  const std::string world_txt = world_record(world, global_cfg.batch_size);
  // The epoch's global batches: the single-process plan at batch world x batch_size.
  auto plan_for = [&](std::uint64_t e) {
    if (!cl) return plan_epoch(data, train_obs, cfg, e);
    auto p = plan_epoch(data, train_obs, global_cfg, e);
    fold_small_last_batch(p, world);
    return p;
  };

  const AugmentationConfig* aug = cfg.augmentation.enabled ? &cfg.augmentation : nullptr;
  // Every epoch plans the same number of batches: the schedule's horizon is known up front and the
  // global step of a resumed run follows from the epoch it resumes at.
  const auto steps_per_epoch =
      cfg.epochs > 0 ? static_cast<std::int64_t>(plan_for(1).size()) : std::int64_t{0};
  const std::int64_t total_steps = steps_per_epoch * cfg.epochs;
  std::int64_t global_step = steps_per_epoch * (start_epoch - 1);
  double lr_now = learning_rate_at(cfg, global_step, total_steps);
  for (int epoch = start_epoch; epoch <= cfg.epochs; ++epoch) {
    const auto e64 = static_cast<std::uint64_t>(epoch);
    const auto t0 = std::chrono::steady_clock::now();
    // dropout (each rank its own masks)
    at::manual_seed(cl ? mix_seed(cfg.seed, e64, 0xd50, static_cast<std::uint64_t>(rank) + 1)
                       : mix_seed(cfg.seed, e64, 0xd50));
    auto plan = plan_for(e64);
    std::size_t total = 0;
    for (const auto& b : plan) total += b.size();
    if (cb.epoch_begin) cb.epoch_begin(epoch, total);
    // A rank's share of global batch i: the contiguous positions [n r / W, n (r + 1) / W), which keep the
    // classes sampler's groups of K together; augmentation is seeded by the position in the global batch.
    std::vector<std::size_t> first, global_size;
    if (cl) {
      for (auto& gb : plan) {
        const std::size_t n = gb.size(), lo = n * static_cast<std::size_t>(rank) / static_cast<std::size_t>(world),
                          hi = n * static_cast<std::size_t>(rank + 1) / static_cast<std::size_t>(world);
        first.push_back(lo);
        global_size.push_back(n);
        gb = std::vector<std::uint32_t>(gb.begin() + static_cast<std::ptrdiff_t>(lo),
                                        gb.begin() + static_cast<std::ptrdiff_t>(hi));
      }
    }
    BatchLoader loader(data, std::move(plan), cfg.preprocessing, aug, mix_seed(cfg.seed, e64, 0xa06),
                       cfg.loader_threads, cfg.prefetch_batches, std::move(first));
    m.train(true);
    Sums tr;
    Batch b;
    TripletMemory memory(cfg.loss.triplet_memory);  // per epoch: a resumed epoch starts as the original did
    std::size_t step_in_epoch = 0, global_done = 0;
    while (loader.next(b)) {
      lr_now = learning_rate_at(cfg, global_step++, total_steps);
      set_learning_rate(opt, lr_now);
      const at::Tensor loss = batch_loss(m, b, cfg, num_classes, tr, true, cfg.loss.triplet_memory > 0 ? &memory : nullptr);
      if (const double v = loss.item<double>(); !std::isfinite(v))
        throw Error("epoch " + std::to_string(epoch) + ", step " + std::to_string(step_in_epoch + 1) +
                    ": the training loss is " + std::to_string(v) + " (the weights diverged or init_model holds "
                    "NaN; lower learning_rate or set grad_clip_norm); no model is exported, the last checkpoint is kept");
      opt.zero_grad();
      // The global loss is the mean over the global batch: each rank's mean weighs by its share.
      const std::size_t n = cl ? global_size[step_in_epoch] : b.size;
      const double share = static_cast<double>(b.size) / static_cast<double>(n);
      if (overlap) cl->begin_step(share);
      loss.backward();
      if (cl) {
        if (overlap) cl->end_step(params, buffers);
        else cl->average_gradients(params, buffers, share);
        global_done += n;
      }
      ++step_in_epoch;
      if (cfg.grad_clip_norm > 0) torch::nn::utils::clip_grad_norm_(params, cfg.grad_clip_norm);
      opt.step();
      if (cb.step) cb.step(cl ? global_done : tr.samples);
    }
    if (cl) reduce(*cl, tr);
    const double train_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EpochMetrics r;
    r.epoch = epoch;
    finish(tr, r.train_loss, r.train_classification, r.train_reconstruction, r.train_triplet, r.train_accuracy);
    r.data_wait_fraction = train_s > 0 ? loader.wait_seconds() / train_s : 0.0;
    r.samples_per_second = train_s > 0 ? static_cast<double>(tr.samples) / train_s : 0.0;
    r.learning_rate = lr_now;

    // Validation: no augmentation, eval mode.
    m.train(false);
    Sums va;
    {
      at::NoGradGuard no_grad;
      auto chunks = chunk(val_obs, static_cast<std::size_t>(cfg.eval_batch_size));
      if (cl) {  // rank r validates chunks r, r + W, ...; the sums are reduced below
        std::vector<std::vector<std::uint32_t>> mine;
        for (std::size_t i = static_cast<std::size_t>(rank); i < chunks.size(); i += static_cast<std::size_t>(world))
          mine.push_back(std::move(chunks[i]));
        chunks = std::move(mine);
      }
      BatchLoader vl(val_data, std::move(chunks), cfg.preprocessing, nullptr, 0, cfg.loader_threads,
                     cfg.prefetch_batches);
      const int val_classes = val && val->num_classes != num_classes ? 0 : num_classes;
      while (vl.next(b)) batch_loss(m, b, cfg, val_classes, va, false);
    }
    if (cl) {
      reduce(*cl, va);
      // Same gradients, same Adam: the weights must agree bit for bit on every rank.
      const auto hashes = cl->allgather(weights_hash(m));
      for (int k = 1; k < world; ++k)
        if (hashes[static_cast<std::size_t>(k)] != hashes[0])
          throw DistributedError("the weights of rank " + std::to_string(k) + " differ from rank 0's after epoch " +
                                 std::to_string(epoch) + " (different LibTorch builds on the machines?)");
      const CommStats cs = cl->take_stats();
      if (cb.message && writer) {
        char buf[160];
        std::snprintf(buf, sizeof buf, "all-reduce: %.1f ms per step%s, %.2f MB of gradients per step, %d ranks",
                      1e3 * cs.allreduce_seconds_per_step, overlap ? " after the backward pass" : "",
                      cs.bytes_per_step / 1e6, world);
        cb.message(buf);
      }
    }
    finish(va, r.val_loss, r.val_classification, r.val_reconstruction, r.val_triplet, r.val_accuracy);
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    summary.epochs.push_back(r);
    if (writer) {
      io::write_file_atomic(out_dir / "metrics.csv", metrics_csv(summary.epochs));
      write_checkpoint(out_dir, epoch, m, opt, summary.epochs, world_txt);
    }
    if (cb.epoch_end) cb.epoch_end(r);
  }
  if (cl) {
    // Every rank has finished its epochs; the semantic head (small, on the frozen descriptor) and the
    // export are rank 0's alone.
    cl->barrier();
    if (!writer) return summary;
  }
  io::write_file_atomic(out_dir / "metrics.csv", metrics_csv(summary.epochs));

  if (cfg.semantic.epochs > 0) summary.semantic = detail::train_semantic_head(m, cfg, data, out_dir, cb);

  m.train(false);
  summary.model_path = out_dir / "model.pt";
  save_module(m, summary.model_path);
  return summary;
}

double time_train_steps(const TrainConfig& cfg, int num_classes, int batch, int steps, double* cpu_seconds_per_step) {
  tune_allocator_for_tensors();
  torch::jit::GraphOptimizerEnabledGuard plain_interpreter(false);
  at::set_num_threads(cfg.threads);
  torch::jit::Module m = build_model(cfg, num_classes);
  auto params = descriptor_parameters(m);
  torch::optim::Adam opt(params, torch::optim::AdamOptions(cfg.learning_rate));
  Batch b;
  b.size = static_cast<std::size_t>(batch);
  at::manual_seed(cfg.seed);
  const auto& p = cfg.preprocessing;
  const at::Tensor occ = (at::rand({batch, 1, p.grid_x, p.grid_y, p.grid_z}) < 0.05).to(at::kFloat).contiguous();
  b.voxels.assign(occ.data_ptr<float>(), occ.data_ptr<float>() + occ.numel());
  b.scales.assign(static_cast<std::size_t>(batch) * 3, 0.1f);
  b.labels.resize(b.size);
  b.semantic.assign(b.size, 0);
  for (std::size_t i = 0; i < b.size; ++i) b.labels[i] = static_cast<std::int64_t>(i % static_cast<std::size_t>(num_classes));
  m.train(true);
  std::vector<double> walls;
  double cpu = 0;
  for (int s = 0; s <= steps; ++s) {
    const auto t0 = std::chrono::steady_clock::now();
    const std::clock_t c0 = std::clock();
    Sums sums;
    const at::Tensor loss = batch_loss(m, b, cfg, num_classes, sums, true);
    opt.zero_grad();
    loss.backward();
    opt.step();
    if (s > 0) {
      walls.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      cpu += static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
    }
  }
  if (cpu_seconds_per_step) *cpu_seconds_per_step = cpu / std::max(1, steps);
  if (walls.empty()) return 0.0;
  std::nth_element(walls.begin(), walls.begin() + static_cast<std::ptrdiff_t>(walls.size() / 2), walls.end());
  return walls[walls.size() / 2];
}

void export_initial_model(const TrainConfig& cfg, int num_classes, const fs::path& path) {
  torch::jit::Module m = build_model(cfg, num_classes);
  m.train(false);
  save_module(m, path);
}

}  // namespace segmap::trainer
