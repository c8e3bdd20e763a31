#include "segmap/trainer/schedule.hpp"

#include <algorithm>
#include <cmath>

namespace segmap::trainer {

double learning_rate_at(const TrainConfig& cfg, std::int64_t step, std::int64_t total_steps) {
  const auto& s = cfg.lr_schedule;
  const double peak = cfg.learning_rate;
  const std::int64_t warm = s.warmup_steps;
  if (step < warm) return peak * static_cast<double>(step + 1) / static_cast<double>(warm);
  const std::int64_t after = step - warm;  // steps finished after the warm-up
  if (s.type == "cosine") {
    const std::int64_t span = std::max<std::int64_t>(1, total_steps - warm - 1);
    const double t = std::clamp(static_cast<double>(after) / static_cast<double>(span), 0.0, 1.0);
    const double lo = s.final_fraction * peak;
    return lo + (peak - lo) * 0.5 * (1.0 + std::cos(M_PI * t));
  }
  if (s.type == "step") return peak * std::pow(s.decay_factor, static_cast<double>(after / s.decay_every_steps));
  return peak;
}

}  // namespace segmap::trainer
