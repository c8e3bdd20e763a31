#pragma once
// The learning-rate schedule of segmap-train: a pure function of the global step, so that a
// resumed run continues it exactly where it stopped. No LibTorch here.

#include <cstdint>

#include "segmap/trainer/config.hpp"

namespace segmap::trainer {

/// Learning rate of global step `step` (0-based) of a run of `total_steps` steps:
///   warm-up: linear from peak / warmup_steps (step 0) to the peak at step warmup_steps - 1;
///   then "constant": the peak; "cosine": from the peak down to final_fraction x peak at the last step;
///   "step": the peak times decay_factor for every decay_every_steps finished after the warm-up.
/// The peak is `cfg.learning_rate`.
double learning_rate_at(const TrainConfig& cfg, std::int64_t step, std::int64_t total_steps);

}  // namespace segmap::trainer
