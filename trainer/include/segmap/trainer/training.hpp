#pragma once
// The training loop: descriptor epochs (with per-epoch checkpoints and exact resume), the optional
// semantic head on the frozen descriptor, metrics and the exported model. No LibTorch in this header.

#include <cstddef>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "segmap/dataset/segment_dataset.hpp"
#include "segmap/trainer/config.hpp"
#include "segmap/trainer/distributed.hpp"

namespace segmap::trainer {

/// One row of metrics.csv. Losses are means over the epoch's samples; NaN when not computed.
/// The reconstruction column is alpha * Lr (the paper's "scaled reconstruction loss").
struct EpochMetrics {
  int epoch = 0;
  double train_loss = 0, train_classification = 0, train_reconstruction = 0, train_triplet = 0, train_accuracy = 0;
  double val_loss = 0, val_classification = 0, val_reconstruction = 0, val_triplet = 0, val_accuracy = 0;
  double seconds = 0, samples_per_second = 0, data_wait_fraction = 0;
  double learning_rate = 0;  ///< of the epoch's last step
};

struct SemanticMetrics {
  int epoch = 0;
  double train_loss = 0, train_accuracy = 0, val_loss = 0, val_accuracy = 0;
  std::size_t train_observations = 0, val_observations = 0;  ///< what the accuracies are over
};

struct TrainCallbacks {
  std::function<void(int epoch, std::size_t total_samples)> epoch_begin;
  std::function<void(std::size_t samples_done)> step;
  std::function<void(const EpochMetrics&)> epoch_end;
  std::function<void(const SemanticMetrics&)> semantic_epoch_end;
  std::function<void(const std::string&)> message;
};

struct TrainSummary {
  std::vector<EpochMetrics> epochs;
  std::vector<SemanticMetrics> semantic;
  int resumed_after_epoch = 0;  ///< 0: started from scratch
  std::filesystem::path model_path;
  std::size_t train_samples = 0, val_samples = 0;
};

/// Trains on the labelled observations of `data` with split kTrain and validates on those with split
/// kValidation (or on every labelled observation of `val` when given). Writes into `out_dir`:
/// metrics.csv, semantic_metrics.csv (when semantic.epochs > 0), checkpoints/ (one per epoch, atomic)
/// and model.pt (the exported TorchScript model). With `resume`, continues after the last checkpoint
/// in out_dir; the result equals an uninterrupted run with the same config (and threads = 1).
/// `config_yaml` is stored next to the outputs for provenance.
/// With a `cluster` of several ranks (join_cluster), trains data-parallel: cfg.batch_size is per rank, every
/// rank takes its share of each global batch, gradients are averaged, and rank 0 alone writes `out_dir`
/// (the other ranks return after the descriptor epochs, without semantic head or model).
TrainSummary train(const TrainConfig& cfg, const dataset::SegmentDataset& data, const dataset::SegmentDataset* val,
                   const std::filesystem::path& out_dir, bool resume, const TrainCallbacks& callbacks = {},
                   const std::string& config_yaml = {}, Cluster* cluster = nullptr);

/// Median seconds of one training step (forward, loss of cfg.loss, backward, Adam) on random input of
/// `batch` samples, after one warm-up step; optionally also the process CPU seconds per step. For benchmarks.
double time_train_steps(const TrainConfig& cfg, int num_classes, int batch, int steps,
                        double* cpu_seconds_per_step = nullptr);

/// Exports a freshly initialised (untrained) model: for benchmarks and tests of the deployment path.
void export_initial_model(const TrainConfig& cfg, int num_classes, const std::filesystem::path& path);

/// The observations (indices into data.observations, ascending) that the semantic head uses: every
/// one with points, or, with max_per_segment > 0, at most that many per segment (sequence, track),
/// evenly spaced in the segment's order of observation and always including its last one.
std::vector<std::uint32_t> semantic_observations(const dataset::SegmentDataset& data, int max_per_segment);

std::string metrics_csv(const std::vector<EpochMetrics>& rows);
std::vector<EpochMetrics> parse_metrics_csv(const std::string& text);
std::string semantic_metrics_csv(const std::vector<SemanticMetrics>& rows);

}  // namespace segmap::trainer
