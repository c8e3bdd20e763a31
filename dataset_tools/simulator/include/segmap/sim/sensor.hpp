#pragma once
// The spinning LiDAR: beam elevations, firing directions, and how a ray hit becomes a
// return (range noise, dropouts, intensity from incidence angle and reflectivity).

#include <cstdint>
#include <vector>

#include "segmap/sim/config.hpp"

namespace segmap::sim {

/// Elevation of each beam [deg], top beam first.
std::vector<double> beam_elevations_deg(const SensorConfig& cfg);

/// Firing directions in the sensor frame (x forward, y left, z up). Ray r = a * beams + b
/// for azimuth step a (azimuth 2 pi a / steps, counter-clockwise from x) and beam b.
struct ScanPattern {
  explicit ScanPattern(const SensorConfig& cfg);
  int beams = 0, steps = 0;
  std::vector<float> x, y, z;
  /// 1 where the ray hits the ego vehicle (sensor.ego_mask): never a return.
  std::vector<std::uint8_t> blocked;
  /// Per azimuth step, when it fires as a fraction of the revolution: tau = 0.5 (1 - az / pi) for its
  /// azimuth az in (-pi, pi] (the laser turns clockwise from behind; tau = 0.5 faces forward).
  std::vector<double> firing_tau;
  std::size_t size() const { return x.size(); }
};

/// True when the unit ray d from the sensor hits the ego car (roof and body boxes in the sensor frame).
bool hits_ego_vehicle(const SensorConfig& cfg, float dx, float dy, float dz);

/// A ray's hit as the ray caster reports it.
struct RayHit {
  /// Distance along the unit ray; negative for no hit.
  float t = -1.f;
  /// |cos| of the angle between the ray and the surface normal.
  float cos_incidence = 0.f;
  std::uint32_t layer = 0, primitive = 0;
};

/// The return of one ray, or nothing (miss, out of range, dropout).
struct Return {
  bool valid = false;
  float range = 0.f, intensity = 0.f;
};

/// Key of one scan's random values: a hash of (seed, frame).
std::uint64_t frame_key(std::uint64_t seed, std::uint64_t frame);

/// Deterministic in (frame key, ray): the same whatever thread computes it.
Return make_return(const SensorConfig& cfg, std::uint64_t frame_key, std::uint32_t ray, const RayHit& hit,
                   float reflectivity);

}  // namespace segmap::sim
