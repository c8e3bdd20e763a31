#pragma once
// Ray casting through Intel Embree 3 (kept out of this header). The scene is three
// instanced layers, each its own BVH: the static town (built once), the parked cars
// of the current epoch, and the moving cars of the current scan.

#include <cstddef>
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

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Sets flush-to-zero and denormals-are-zero for the calling thread (Embree's advice).
void enable_ftz_daz();

}  // namespace segmap::sim
