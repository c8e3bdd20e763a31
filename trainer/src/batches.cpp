#include "segmap/trainer/batches.hpp"

#include <algorithm>
#include <chrono>
#include <map>
#include <numeric>
#include <random>

#include "segmap/common/error.hpp"
#include "segmap/trainer/augmentation.hpp"

namespace segmap::trainer {

void build_batch(const dataset::SegmentDataset& data, const std::vector<std::uint32_t>& observations,
                 const description::PreprocessingConfig& pre, const AugmentationConfig* augment,
                 std::uint64_t sample_seed, Batch& out, std::size_t first_index) {
  const std::size_t n = observations.size(), cells = pre.cells();
  out.size = n;
  out.voxels.resize(n * cells);
  out.scales.resize(n * 3);
  out.labels.resize(n);
  out.semantic.resize(n);
  out.observations = observations;
  for (std::size_t i = 0; i < n; ++i) {
    const auto& obs = data.observations.at(observations[i]);
    Eigen::Vector3f s;
    if (augment && augment->enabled) {
      const std::size_t g = first_index + i;
      std::mt19937_64 rng(mix_seed(sample_seed, g));
      // The sensor effects come first, from their own streams; with all of them off augment_points gets the
      // dataset's points and its generator alone decides the sample.
      const bool sense = has_sensor_effects(*augment);
      const auto sensed = sense ? augment_sensor_effects(obs.points, *augment, mix_seed(sample_seed, g, 0x5e45))
                                : std::vector<Eigen::Vector3f>{};
      s = description::voxelize_segment(augment_points(sense ? sensed : obs.points, *augment, rng), pre,
                                        &out.voxels[i * cells]);
      if (draw_flip(*augment, mix_seed(sample_seed, g, 0xf11b))) rotate_grid_180(&out.voxels[i * cells], pre);
    } else {
      s = description::voxelize_segment(obs.points, pre, &out.voxels[i * cells]);
    }
    for (int k = 0; k < 3; ++k) out.scales[i * 3 + k] = s[k];
    out.labels[i] = obs.class_id;
    out.semantic[i] = static_cast<std::int64_t>(obs.segment_class);
  }
}

std::vector<std::uint32_t> labelled_observations(const dataset::SegmentDataset& data, dataset::Split split) {
  std::vector<std::uint32_t> out;
  for (std::size_t i = 0; i < data.observations.size(); ++i) {
    const auto& o = data.observations[i];
    if (o.class_id >= 0 && o.split == split && !o.points.empty()) out.push_back(static_cast<std::uint32_t>(i));
  }
  return out;
}

std::vector<std::vector<std::uint32_t>> chunk(const std::vector<std::uint32_t>& observations, std::size_t size) {
  std::vector<std::vector<std::uint32_t>> out;
  for (std::size_t i = 0; i < observations.size(); i += size)
    out.emplace_back(observations.begin() + static_cast<std::ptrdiff_t>(i),
                     observations.begin() + static_cast<std::ptrdiff_t>(std::min(observations.size(), i + size)));
  return out;
}

std::vector<std::vector<std::uint32_t>> plan_epoch(const dataset::SegmentDataset& data,
                                                   const std::vector<std::uint32_t>& observations,
                                                   const TrainConfig& cfg, std::uint64_t epoch) {
  std::mt19937_64 rng(mix_seed(cfg.seed, epoch, 0x5eed));
  const std::size_t bs = static_cast<std::size_t>(cfg.batch_size);
  std::vector<std::vector<std::uint32_t>> plan;
  if (cfg.sampler == "shuffle") {
    std::vector<std::uint32_t> order = observations;
    shuffle(order, rng);
    plan = chunk(order, bs);
    // A last batch of one sample breaks batch norm; fold it into the previous one.
    if (plan.size() > 1 && plan.back().size() < 2) {
      plan[plan.size() - 2].push_back(plan.back()[0]);
      plan.pop_back();
    }
  } else {
    std::map<std::int32_t, std::vector<std::uint32_t>> by_class;
    for (std::uint32_t i : observations) by_class[data.observations[i].class_id].push_back(i);
    std::vector<std::vector<std::uint32_t>> classes;
    for (auto& kv : by_class)
      if (kv.second.size() >= 2) classes.push_back(kv.second);
    if (classes.size() < 2)
      throw InputError("sampler 'classes' needs at least 2 training classes with 2 or more observations");
    const bool across_tracks = cfg.class_pairing == "across_tracks";
    std::vector<std::vector<std::vector<std::uint32_t>>> tracks_of_class;  // its observations by (sequence, track)
    if (across_tracks)
      for (const auto& members : classes) {
        std::map<std::pair<std::uint32_t, std::uint32_t>, std::vector<std::uint32_t>> by_track;
        for (std::uint32_t i : members) by_track[{data.observations[i].sequence, data.observations[i].track}].push_back(i);
        auto& out = tracks_of_class.emplace_back();
        for (auto& kv : by_track) out.push_back(std::move(kv.second));
      }
    const std::size_t k = static_cast<std::size_t>(cfg.samples_per_class);
    const std::size_t p = std::max<std::size_t>(2, bs / k);
    const std::size_t num_batches = std::max<std::size_t>(1, (observations.size() + bs - 1) / bs);
    std::vector<std::size_t> class_order;
    for (std::size_t b = 0; b < num_batches; ++b) {
      std::vector<std::uint32_t> batch;
      for (std::size_t j = 0; j < std::min(p, classes.size()); ++j) {
        if (class_order.empty()) {
          class_order.resize(classes.size());
          std::iota(class_order.begin(), class_order.end(), 0);
          shuffle(class_order, rng);
        }
        const std::size_t c = class_order.back();
        class_order.pop_back();
        if (across_tracks) {
          // One observation from each track in turn (tracks and their observations in random order).
          auto tracks = tracks_of_class[c];
          shuffle(tracks, rng);
          for (auto& t : tracks) shuffle(t, rng);
          for (std::size_t m = 0; m < k; ++m) {
            const auto& t = tracks[m % tracks.size()];
            batch.push_back(t[(m / tracks.size()) % t.size()]);
          }
          continue;
        }
        auto members = classes[c];
        shuffle(members, rng);
        for (std::size_t m = 0; m < k; ++m) batch.push_back(members[m % members.size()]);
      }
      plan.push_back(std::move(batch));
    }
  }
  if (cfg.max_batches_per_epoch > 0 && plan.size() > static_cast<std::size_t>(cfg.max_batches_per_epoch))
    plan.resize(static_cast<std::size_t>(cfg.max_batches_per_epoch));
  return plan;
}

BatchLoader::BatchLoader(const dataset::SegmentDataset& data, std::vector<std::vector<std::uint32_t>> plan,
                         const description::PreprocessingConfig& pre, const AugmentationConfig* augment,
                         std::uint64_t seed, int threads, int prefetch, std::vector<std::size_t> first_index)
    : data_(data),
      plan_(std::move(plan)),
      first_index_(std::move(first_index)),
      pre_(pre),
      augment_(augment ? *augment : AugmentationConfig{}),
      do_augment_(augment != nullptr),
      seed_(seed),
      prefetch_(static_cast<std::size_t>(std::max(1, prefetch))) {
  const std::size_t t = static_cast<std::size_t>(std::max(1, threads));
  for (std::size_t i = 0; i < t; ++i) threads_.emplace_back([this, i, t] { work(i, t); });
}

BatchLoader::~BatchLoader() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  for (auto& t : threads_) t.join();
}

void BatchLoader::work(std::size_t first, std::size_t stride) {
  try {
    for (std::size_t b = first; b < plan_.size(); b += stride) {
      {
        std::unique_lock<std::mutex> lock(mutex_);
        cv_.wait(lock, [&] { return stop_ || b < next_ + prefetch_; });
        if (stop_) return;
      }
      Batch batch;
      build_batch(data_, plan_[b], pre_, do_augment_ ? &augment_ : nullptr, mix_seed(seed_, b), batch,
                  b < first_index_.size() ? first_index_[b] : 0);
      {
        std::lock_guard<std::mutex> lock(mutex_);
        ready_.emplace(b, std::move(batch));
      }
      cv_.notify_all();
    }
  } catch (...) {
    std::lock_guard<std::mutex> lock(mutex_);
    error_ = std::current_exception();
    cv_.notify_all();
  }
}

bool BatchLoader::next(Batch& out) {
  if (next_ >= plan_.size()) return false;
  const auto t0 = std::chrono::steady_clock::now();
  std::unique_lock<std::mutex> lock(mutex_);
  cv_.wait(lock, [&] { return error_ || ready_.count(next_) > 0; });
  if (error_) std::rethrow_exception(error_);
  auto it = ready_.find(next_);
  out = std::move(it->second);
  ready_.erase(it);
  ++next_;
  lock.unlock();
  cv_.notify_all();
  wait_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return true;
}

}  // namespace segmap::trainer
