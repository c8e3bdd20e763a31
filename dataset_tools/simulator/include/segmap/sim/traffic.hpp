#pragma once
// What changes while the ego vehicle drives: parked cars that leave, come back or are
// re-parked between visits (only while out of sensor range, so a change is never seen
// happening), and cars driving loops through the town (semantic id 252).

#include <cstdint>
#include <vector>

#include "segmap/sim/config.hpp"
#include "segmap/sim/drive.hpp"
#include "segmap/sim/world.hpp"

namespace segmap::sim {

class Traffic {
 public:
  /// Plans every change for the whole drive up front (so any scan can be made on its own).
  /// New instance ids come from `world.next_instance`.
  Traffic(World& world, const TrafficConfig& cfg, const Drive& drive, double sensor_range, std::uint64_t seed);

  std::size_t num_epochs() const { return num_epochs_; }
  std::size_t epoch_of(double t) const;
  /// Parked cars during `epoch`, appended to `mesh` with objects in `objects`.
  void parked_cars(std::size_t epoch, Mesh& mesh, std::vector<ObjectInfo>& objects) const;
  /// Moving cars at time t between 7 m and `range` from `ego`.
  void moving_cars(double t, const Eigen::Vector3d& ego, double range, Mesh& mesh, std::vector<ObjectInfo>& objects) const;
  /// Parked cars that changed (left, came back or moved) over the drive.
  std::size_t num_changes() const { return changes_; }

 private:
  struct Parked {
    bool present = true;
    Eigen::Vector2d centre;
    double heading = 0;
    CarShape shape;
    float reflectivity = 0.5f;
    std::uint16_t instance = 0;
  };
  struct Mover {
    Path path;
    double s_begin = 0, lap = 1, s0 = 0, speed = 9;
    CarShape shape;
    float reflectivity = 0.5f;
    std::uint16_t instance = 0;
  };
  const World* world_;
  double period_;
  std::size_t num_epochs_ = 1, changes_ = 0;
  std::vector<std::vector<Parked>> parked_;  // [epoch][slot]
  std::vector<Mover> movers_;
};

}  // namespace segmap::sim
