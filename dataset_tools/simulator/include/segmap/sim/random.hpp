#pragma once
// Deterministic random numbers. The simulator never uses std:: distributions (their
// output differs between standard libraries) and draws per-ray values from a hash of
// (seed, frame, ray), so results do not depend on threads or on resuming a run.

#include <cmath>
#include <cstdint>

namespace segmap::sim {

constexpr std::uint64_t mix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

constexpr std::uint64_t hash_combine(std::uint64_t a, std::uint64_t b) { return mix64(a ^ mix64(b)); }

template <class... T>
constexpr std::uint64_t hash_of(std::uint64_t a, T... rest) {
  ((a = hash_combine(a, static_cast<std::uint64_t>(rest))), ...);
  return a;
}

/// Uniform in [0, 1) from 53 bits of a hash.
inline double unit_from_hash(std::uint64_t h) { return static_cast<double>(h >> 11) * 0x1.0p-53; }

/// Standard normal from two hashes (Box-Muller).
inline double normal_from_hash(std::uint64_t h1, std::uint64_t h2) {
  const double u1 = 1.0 - unit_from_hash(h1);  // (0, 1]
  const double u2 = unit_from_hash(h2);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

/// Approximately standard normal from one hash: the sum of its four 16-bit parts
/// (Irwin-Hall, bounded at +-3.46; no log or cos, for the per-ray noise).
inline double fast_normal_from_hash(std::uint64_t h) {
  const double s = static_cast<double>((h & 0xFFFFu) + ((h >> 16) & 0xFFFFu) + ((h >> 32) & 0xFFFFu) + (h >> 48));
  return (s * (1.0 / 65536.0) - 2.0) * 1.7320508075688772;
}

/// Sequential generator (splitmix64) for world generation and drives.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : state_(mix64(seed)) {}
  std::uint64_t next() { return mix64(state_ += 0x9E3779B97F4A7C15ull); }
  double uniform() { return unit_from_hash(next()); }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  /// Integer in [lo, hi].
  int integer(int lo, int hi) { return lo + uniform_int(hi - lo + 1); }
  bool chance(double p) { return uniform() < p; }
  double normal() { return normal_from_hash(next(), next()); }
  double normal(double mean, double sd) { return mean + sd * normal(); }

 private:
  int uniform_int(int n) {
    const int k = static_cast<int>(uniform() * n);
    return k >= n ? n - 1 : k;
  }
  std::uint64_t state_;
};

}  // namespace segmap::sim
