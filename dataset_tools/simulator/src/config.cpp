// Checks across config fields (single-field ranges are checked by the config system).

#include "segmap/common/error.hpp"
#include "segmap/sim/config.hpp"

namespace segmap::sim {

void check(const SimConfig& c) {
  if (c.world.building_max_height_m < c.world.building_min_height_m)
    throw ConfigError("world.building_max_height_m is below world.building_min_height_m");
  if (c.drive.speed_max_mps < c.drive.speed_min_mps) throw ConfigError("drive.speed_max_mps is below drive.speed_min_mps");
  if (c.sensor.fov_down_deg >= c.sensor.fov_up_deg) throw ConfigError("sensor.fov_down_deg must be below sensor.fov_up_deg");
  if (c.sensor.min_range_m >= c.sensor.max_range_m) throw ConfigError("sensor.min_range_m must be below sensor.max_range_m");
  if (c.drive.turn_radius_m + c.drive.lane_offset_m > c.world.block_min_m / 2 - 5)
    throw ConfigError("drive.turn_radius_m is too large for world.block_min_m");
  if (c.drive.lane_offset_m > c.world.road_width_m / 2) throw ConfigError("drive.lane_offset_m puts the car off the road");
  if (c.drive.pattern == "waypoints" && c.drive.waypoints.empty())
    throw ConfigError("drive.pattern is 'waypoints' but drive.waypoints is empty");
}

}  // namespace segmap::sim
