#pragma once
// The data pipeline: which observations form each batch of an epoch, and background threads
// that augment and voxelize them (through the same libsegmap preprocessing that deployment
// uses) while the network trains on the previous batch. No LibTorch here: a Batch is plain
// float buffers that the training loop wraps without copying.

#include <condition_variable>
#include <cstdint>
#include <map>
#include <mutex>
#include <random>
#include <thread>
#include <vector>

#include "segmap/dataset/segment_dataset.hpp"
#include "segmap/trainer/config.hpp"

namespace segmap::trainer {

struct Batch {
  std::size_t size = 0;
  std::vector<float> voxels;           ///< size * cells, layout [N, 1, grid_x, grid_y, grid_z]
  std::vector<float> scales;           ///< size * 3
  std::vector<std::int64_t> labels;    ///< class_id (-1 when the observation has none)
  std::vector<std::int64_t> semantic;  ///< SegmentClass as integer
  std::vector<std::uint32_t> observations;
};

/// Voxelizes (and, when `augment` is given, first augments with a generator seeded by `sample_seed`)
/// the observations into `out`. The one batch builder of training, validation and description.
/// `first_index`: position of observations[0] in its global batch (a rank's share of a distributed
/// batch), so that each sample's augmentation depends on its place in the global batch only.
void build_batch(const dataset::SegmentDataset& data, const std::vector<std::uint32_t>& observations,
                 const description::PreprocessingConfig& pre, const AugmentationConfig* augment,
                 std::uint64_t sample_seed, Batch& out, std::size_t first_index = 0);

/// Observations usable for descriptor training: class_id >= 0 and the given split.
std::vector<std::uint32_t> labelled_observations(const dataset::SegmentDataset& data, dataset::Split split);

/// The batches of one epoch, a pure function of (seed, epoch): "shuffle" visits every observation
/// once; "classes" builds P x K batches (P = batch_size / K classes with >= 2 observations).
std::vector<std::vector<std::uint32_t>> plan_epoch(const dataset::SegmentDataset& data,
                                                   const std::vector<std::uint32_t>& observations,
                                                   const TrainConfig& cfg, std::uint64_t epoch);

/// Fisher-Yates with our own index draw (std::shuffle's use of the generator is unspecified, so
/// results would differ between standard libraries).
template <class T>
void shuffle(std::vector<T>& v, std::mt19937_64& rng) {
  for (std::size_t i = v.size(); i > 1; --i) std::swap(v[i - 1], v[rng() % i]);
}

/// Consecutive chunks of `observations` (no shuffling), for validation and description.
std::vector<std::vector<std::uint32_t>> chunk(const std::vector<std::uint32_t>& observations, std::size_t size);

/// Prepares the planned batches in background threads, in order, at most `prefetch` ahead.
/// Batch i's content depends only on (seed, epoch, i), never on thread timing. `first_index[i]`
/// (empty: all 0) is batch i's offset in its global batch (see build_batch).
class BatchLoader {
 public:
  BatchLoader(const dataset::SegmentDataset& data, std::vector<std::vector<std::uint32_t>> plan,
              const description::PreprocessingConfig& pre, const AugmentationConfig* augment,
              std::uint64_t seed, int threads, int prefetch, std::vector<std::size_t> first_index = {});
  ~BatchLoader();
  BatchLoader(const BatchLoader&) = delete;
  BatchLoader& operator=(const BatchLoader&) = delete;

  std::size_t num_batches() const { return plan_.size(); }
  /// Blocks until batch `next` is ready and returns it; false after the last one.
  bool next(Batch& out);
  /// Seconds spent blocked in next() so far.
  double wait_seconds() const { return wait_s_; }

 private:
  void work(std::size_t first, std::size_t stride);

  const dataset::SegmentDataset& data_;
  std::vector<std::vector<std::uint32_t>> plan_;
  std::vector<std::size_t> first_index_;
  description::PreprocessingConfig pre_;
  AugmentationConfig augment_;
  bool do_augment_;
  std::uint64_t seed_;
  std::size_t prefetch_, next_ = 0;
  std::map<std::size_t, Batch> ready_;
  std::mutex mutex_;
  std::condition_variable cv_;
  bool stop_ = false;
  std::exception_ptr error_;
  double wait_s_ = 0.0;
  std::vector<std::thread> threads_;
};

}  // namespace segmap::trainer
