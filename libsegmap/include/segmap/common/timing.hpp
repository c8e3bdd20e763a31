#pragma once
// Wall-clock helpers of the per-stage timings (segmentation, description, verification, ...).

#include <chrono>

namespace segmap {

using Clock = std::chrono::steady_clock;

/// Milliseconds elapsed since t0.
inline double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

}  // namespace segmap
