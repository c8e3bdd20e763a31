#include "segmap/sim/sensor.hpp"

#include <algorithm>
#include <cmath>

#include "segmap/sim/random.hpp"

namespace segmap::sim {

std::vector<double> beam_elevations_deg(const SensorConfig& cfg) {
  std::vector<double> e(static_cast<std::size_t>(cfg.beams));
  const double up = cfg.fov_up_deg, span = cfg.fov_down_deg - cfg.fov_up_deg;
  const int n = cfg.beams;
  if (n == 1) return {up};
  if (cfg.layout == "uniform" || n < 4) {
    for (int b = 0; b < n; ++b) e[static_cast<std::size_t>(b)] = up + span * b / (n - 1);
    return e;
  }
  // HDL-64E: the upper block's 32 lasers cover the top 38.5 % of the field of view
  // (about 1/3 deg apart), the lower block's 32 the rest (about 1/2 deg apart).
  const int upper = n / 2, lower = n - upper;
  for (int b = 0; b < upper; ++b) e[static_cast<std::size_t>(b)] = up + span * 0.385 * b / (upper - 1);
  for (int b = 0; b < lower; ++b)
    e[static_cast<std::size_t>(upper + b)] = up + span * (0.404 + 0.596 * b / (lower - 1));
  return e;
}

namespace {

bool ray_hits_box(float dx, float dy, float dz, const float lo[3], const float hi[3]) {
  const float d[3] = {dx, dy, dz};
  float t0 = 0.f, t1 = 1e9f;
  for (int k = 0; k < 3; ++k) {
    if (std::abs(d[k]) < 1e-9f) {
      if (lo[k] > 0.f || hi[k] < 0.f) return false;
      continue;
    }
    float a = lo[k] / d[k], b = hi[k] / d[k];
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
  }
  return t0 <= t1;
}

}  // namespace

bool hits_ego_vehicle(const SensorConfig& cfg, float dx, float dy, float dz) {
  if (!cfg.ego_mask) return false;
  // A VW Passat estate like KITTI's, the sensor on a rack above the roof, a little ahead of
  // the roof's centre. Boxes relative to the sensor [m].
  const float ground = static_cast<float>(-cfg.height_m);
  // Sized (least squares over the lower 32 beams) so that the share of each beam it hides
  // matches the missing returns per beam of the nine real scans in the fixtures: none above
  // -15 deg, about 10 % at -17 deg, 20 % at -20 deg, 43 % on the lowest beam.
  const float roof_lo[3] = {-1.3f, -0.8f, ground}, roof_hi[3] = {-0.2f, 0.8f, -0.5f};
  const float body_lo[3] = {-2.8f, -0.92f, ground}, body_hi[3] = {2.0f, 0.92f, -0.80f};
  return ray_hits_box(dx, dy, dz, roof_lo, roof_hi) || ray_hits_box(dx, dy, dz, body_lo, body_hi);
}

ScanPattern::ScanPattern(const SensorConfig& cfg) : beams(cfg.beams), steps(cfg.azimuth_steps) {
  const auto elev = beam_elevations_deg(cfg);
  const std::size_t n = static_cast<std::size_t>(beams) * static_cast<std::size_t>(steps);
  x.resize(n);
  y.resize(n);
  z.resize(n);
  blocked.resize(n);
  firing_tau.resize(static_cast<std::size_t>(steps));
  for (int a = 0; a < steps; ++a) {
    const double az = 2 * M_PI * a / steps;
    firing_tau[static_cast<std::size_t>(a)] = 0.5 * (1.0 - std::atan2(std::sin(az), std::cos(az)) / M_PI);
    for (int b = 0; b < beams; ++b) {
      const double el = elev[static_cast<std::size_t>(b)] * M_PI / 180;
      const std::size_t r = static_cast<std::size_t>(a) * static_cast<std::size_t>(beams) + static_cast<std::size_t>(b);
      x[r] = static_cast<float>(std::cos(el) * std::cos(az));
      y[r] = static_cast<float>(std::cos(el) * std::sin(az));
      z[r] = static_cast<float>(std::sin(el));
      blocked[r] = hits_ego_vehicle(cfg, x[r], y[r], z[r]) ? 1 : 0;
    }
  }
}

std::uint64_t frame_key(std::uint64_t seed, std::uint64_t frame) { return hash_of(seed, 0xf7a3e, frame); }

Return make_return(const SensorConfig& cfg, std::uint64_t key, std::uint32_t ray, const RayHit& hit,
                   float reflectivity) {
  Return r;
  if (hit.t < 0) return r;
  const std::uint64_t h = mix64(key + 0x9E3779B97F4A7C15ull * ray);
  const std::uint64_t g = mix64(h + 1);
  const double range = hit.t + cfg.range_noise_m * fast_normal_from_hash(g);
  if (range < cfg.min_range_m || range > cfg.max_range_m) return r;
  // Dropouts: a base rate, more at grazing incidence, and dark surfaces far away.
  const double c = hit.cos_incidence;
  const double far = std::clamp((range - 0.5 * cfg.max_range_m) / (0.5 * cfg.max_range_m), 0.0, 1.0);
  double p_drop = cfg.dropout_prob + 0.5 * std::max(0.0, 1.0 - c / 0.1) + far * far * (1.0 - reflectivity);
  if (unit_from_hash(h) < p_drop) return r;
  // Intensity: Lambertian-like in the incidence angle, falling slowly with range.
  double in = reflectivity * (0.55 + 0.45 * c) * (1.0 - 0.35 * range / cfg.max_range_m);
  in += cfg.intensity_noise * fast_normal_from_hash(mix64(g));
  r.valid = true;
  r.range = static_cast<float>(range);
  // KITTI's intensities come in steps of 0.01.
  r.intensity = static_cast<float>(static_cast<int>(std::clamp(in, 0.0, 0.99) * 100.0 + 0.5)) * 0.01f;
  return r;
}

}  // namespace segmap::sim
