// The semantic head on frozen descriptors (training.cpp calls it after the descriptor's epochs).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <random>
#include <set>

#include <torch/torch.h>

#include "segmap/common/error.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/trainer/augmentation.hpp"
#include "segmap/trainer/batches.hpp"
#include "segmap/trainer/model.hpp"
#include "training_internal.hpp"

namespace fs = std::filesystem;

namespace segmap::trainer {

namespace detail {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}  // namespace

std::vector<SemanticMetrics> train_semantic_head(torch::jit::Module& m, const TrainConfig& cfg,
                                                 const dataset::SegmentDataset& data, const fs::path& out_dir,
                                                 const TrainCallbacks& cb) {
  const auto& sc = cfg.semantic;
  // Every observation with points; split 70/30 by segment (sequence, track).
  const std::vector<std::uint32_t> all_obs = semantic_observations(data, 0);
  std::set<std::pair<std::uint32_t, std::uint32_t>> segments;
  for (std::uint32_t i : all_obs) segments.insert({data.observations[i].sequence, data.observations[i].track});
  if (segments.size() < 2) throw InputError("the semantic head needs at least 2 segments");
  std::vector<std::pair<std::uint64_t, std::pair<std::uint32_t, std::uint32_t>>> keyed;
  for (const auto& s : segments) keyed.push_back({mix_seed(cfg.seed, 0x5e3a, s.first, s.second), s});
  std::sort(keyed.begin(), keyed.end());
  std::set<std::pair<std::uint32_t, std::uint32_t>> train_segments;
  const std::size_t n_train = std::max<std::size_t>(
      1, std::min(keyed.size() - 1, static_cast<std::size_t>(std::lround(sc.train_fraction * keyed.size()))));
  for (std::size_t i = 0; i < n_train; ++i) train_segments.insert(keyed[i].second);
  // Training segments contribute at most max_observations_per_segment observations; validation
  // segments all of theirs (or a seeded sample of max_validation_observations), so that the
  // validation figure does not depend on the training cap.
  std::vector<std::uint32_t> obs;
  {
    const std::vector<std::uint32_t> capped = semantic_observations(data, sc.max_observations_per_segment);
    const auto is_train = [&](std::uint32_t i) {
      return train_segments.count({data.observations[i].sequence, data.observations[i].track}) > 0;
    };
    for (std::uint32_t i : capped)
      if (is_train(i)) obs.push_back(i);
    std::vector<std::pair<std::uint64_t, std::uint32_t>> val;
    for (std::uint32_t i : all_obs)
      if (!is_train(i)) val.push_back({mix_seed(cfg.seed, 0x5e3d, i), i});
    if (sc.max_validation_observations > 0 && val.size() > std::size_t(sc.max_validation_observations)) {
      std::sort(val.begin(), val.end());
      val.resize(std::size_t(sc.max_validation_observations));
    }
    for (const auto& v : val) obs.push_back(v.second);
    std::sort(obs.begin(), obs.end());
  }

  // Frozen descriptors of every observation (eval mode, no augmentation).
  const auto t_desc = std::chrono::steady_clock::now();
  m.train(false);
  at::Tensor desc, labels;
  {
    c10::InferenceMode guard;
    std::vector<at::Tensor> parts;
    std::vector<int64_t> sem;
    for (const auto& c : chunk(obs, static_cast<std::size_t>(cfg.eval_batch_size))) {
      Batch b;
      build_batch(data, c, cfg.preprocessing, nullptr, 0, b);
      parts.push_back(encode(m, voxels_tensor(b, cfg.preprocessing), scales_tensor(b)));
      sem.insert(sem.end(), b.semantic.begin(), b.semantic.end());
    }
    desc = at::cat(parts).clone();
    labels = at::tensor(sem, at::kLong);
  }
  desc = desc.detach().clone();
  labels = labels.clone();
  if (cb.message) {
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_desc).count();
    char buf[128];
    std::snprintf(buf, sizeof buf, "semantic head: descriptors of %zu observations in %.1f s", obs.size(), secs);
    cb.message(buf);
  }
  const auto t_head = std::chrono::steady_clock::now();
  std::vector<int64_t> tr, va;
  for (std::size_t i = 0; i < obs.size(); ++i) {
    const auto& o = data.observations[obs[i]];
    (train_segments.count({o.sequence, o.track}) ? tr : va).push_back(static_cast<int64_t>(i));
  }
  const at::Tensor tr_idx = at::tensor(tr, at::kLong), va_idx = at::tensor(va, at::kLong);
  if (cb.message)
    cb.message("semantic head: " + std::to_string(train_segments.size()) + " training segments (" +
               std::to_string(tr.size()) + " observations), " + std::to_string(segments.size() - train_segments.size()) +
               " validation segments (" + std::to_string(va.size()) + " observations)");

  if (cb.message && !va.empty()) {
    // The accuracy of always answering the most frequent class: what the head must beat.
    const at::Tensor counts = at::bincount(labels.index_select(0, at::tensor(va, at::kLong)), {}, 3);
    cb.message("semantic head: always answering the most frequent validation class would score " +
               std::to_string(100.0 * counts.max().item<double>() / static_cast<double>(va.size())).substr(0, 4) + "%");
  }
  auto params = semantic_parameters(m);
  torch::optim::Adam opt(params, torch::optim::AdamOptions(sc.learning_rate));
  std::vector<SemanticMetrics> rows;
  auto accuracy = [&](const at::Tensor& idx, double& loss) {
    if (idx.numel() == 0) {
      loss = kNaN;
      return kNaN;
    }
    at::NoGradGuard ng;
    const at::Tensor logits = call(m, "classify", desc.index_select(0, idx));
    const at::Tensor y = labels.index_select(0, idx);
    loss = at::cross_entropy_loss(logits, y).item<double>();
    return (logits.argmax(1) == y).to(at::kDouble).mean().item<double>();
  };
  for (int e = 1; e <= sc.epochs; ++e) {
    at::manual_seed(mix_seed(cfg.seed, 0x5e3b, static_cast<std::uint64_t>(e)));
    std::mt19937_64 rng(mix_seed(cfg.seed, 0x5e3c, static_cast<std::uint64_t>(e)));
    std::vector<int64_t> order = tr;
    shuffle(order, rng);
    m.train(true);
    for (std::size_t i = 0; i < order.size(); i += static_cast<std::size_t>(sc.batch_size)) {
      const std::vector<int64_t> part(order.begin() + static_cast<std::ptrdiff_t>(i),
                                      order.begin() + static_cast<std::ptrdiff_t>(std::min(order.size(), i + sc.batch_size)));
      const at::Tensor idx = at::tensor(part, at::kLong);
      const at::Tensor loss =
          at::cross_entropy_loss(call(m, "classify", desc.index_select(0, idx)), labels.index_select(0, idx));
      opt.zero_grad();
      loss.backward();
      opt.step();
    }
    m.train(false);
    SemanticMetrics r;
    r.epoch = e;
    r.train_accuracy = accuracy(tr_idx, r.train_loss);
    r.val_accuracy = accuracy(va_idx, r.val_loss);
    r.train_observations = tr.size();
    r.val_observations = va.size();
    rows.push_back(r);
    if (cb.semantic_epoch_end) cb.semantic_epoch_end(r);
  }
  if (cb.message) {
    char buf[128];
    std::snprintf(buf, sizeof buf, "semantic head: %d epochs in %.1f s", sc.epochs,
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - t_head).count());
    cb.message(buf);
  }
  m.setattr("semantic_trained", true);
  io::write_file_atomic(out_dir / "semantic_metrics.csv", semantic_metrics_csv(rows));
  return rows;
}

}  // namespace detail

std::vector<std::uint32_t> semantic_observations(const dataset::SegmentDataset& data, int max_per_segment) {
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::vector<std::uint32_t>> by_segment;
  for (std::size_t i = 0; i < data.observations.size(); ++i) {
    const auto& o = data.observations[i];
    if (!o.points.empty()) by_segment[{o.sequence, o.track}].push_back(static_cast<std::uint32_t>(i));
  }
  std::vector<std::uint32_t> out;
  for (const auto& [segment, list] : by_segment) {
    const std::size_t n = list.size();
    const std::size_t k = max_per_segment > 0 ? std::min(n, static_cast<std::size_t>(max_per_segment)) : n;
    // The j-th of k evenly spaced picks is the observation at ceil((j + 1) n / k) - 1: the last pick is n - 1.
    for (std::size_t j = 0; j < k; ++j) out.push_back(list[((j + 1) * n + k - 1) / k - 1]);
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace segmap::trainer
