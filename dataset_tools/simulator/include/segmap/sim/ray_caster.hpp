#pragma once
// Ray casting through Intel Embree 3 (kept out of this header). The scene is three
// instanced layers, each its own BVH: the static town (built once), the parked cars
// of the current epoch, and the moving cars of the current scan.

#include <cstddef>
#include <cstdint>
#include <memory>

#include <Eigen/Core>

#include "segmap/sim/mesh.hpp"
#include "segmap/sim/sensor.hpp"

namespace segmap::sim {

class RayCaster {
 public:
  static constexpr unsigned kLayers = 3;
  RayCaster();
  ~RayCaster();
  RayCaster(const RayCaster&) = delete;
  RayCaster& operator=(const RayCaster&) = delete;

  /// Replaces the geometry of `layer` (an empty mesh removes it). Call commit() before cast().
  void set_layer(unsigned layer, const Mesh& mesh);
  void commit();

  /// Casts n rays from `origin` along the unit directions (dx, dy, dz) in 16-wide coherent packets,
  /// hits in [tnear, tfar]. Safe to call from several threads at once between commits.
  void cast(const Eigen::Vector3f& origin, const float* dx, const float* dy, const float* dz, std::size_t n,
            float tnear, float tfar, RayHit* hits) const;
  /// The same with an origin per ray, (ox[i], oy[i], oz[i]): a sensor that moves while it fires.
  void cast(const float* ox, const float* oy, const float* oz, const float* dx, const float* dy, const float* dz,
            std::size_t n, float tnear, float tfar, RayHit* hits) const;
  /// One ray (continuing through partly transparent surfaces: trace_through).
  RayHit cast_one(const Eigen::Vector3f& origin, const Eigen::Vector3f& dir, float tnear, float tfar) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  // Both cast()s: origin o, or ox/oy/oz per ray when ox is not null.
  void cast_packets(const Eigen::Vector3f& o, const float* ox, const float* oy, const float* oz, const float* dx,
                    const float* dy, const float* dz, std::size_t n, float tnear, float tfar, RayHit* hits) const;
};

/// Whether the ray `ray` of the frame with hash `key` goes on through the `crossing`-th partly
/// transparent surface it meets (probability `transmission`): a hash, so the same every run.
bool passes_through(std::uint64_t key, std::uint32_t ray, int crossing, float transmission);

/// At most this many transparent surfaces are crossed by one ray; the next one returns it.
constexpr int kMaxCrossings = 8;

/// Follows a ray from its first hit through partly transparent surfaces: while the surface hit
/// has transmission t > 0 (`transmission_of(hit)`) and passes_through() says so, the ray goes on
/// from just behind it. Returns the hit that returns the ray (t < 0: none).
template <class TransmissionOf>
RayHit trace_through(const RayCaster& caster, const Eigen::Vector3f& origin, const Eigen::Vector3f& dir, float tfar,
                     RayHit hit, std::uint64_t key, std::uint32_t ray, const TransmissionOf& transmission_of) {
  for (int crossing = 0; hit.t >= 0 && crossing < kMaxCrossings; ++crossing) {
    const float t = transmission_of(hit);
    if (!(t > 0.f) || !passes_through(key, ray, crossing, t)) break;
    hit = caster.cast_one(origin, dir, hit.t + 1e-3f, tfar);
  }
  return hit;
}

/// Sets flush-to-zero and denormals-are-zero for the calling thread (Embree's advice).
void enable_ftz_daz();

}  // namespace segmap::sim
