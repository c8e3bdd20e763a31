#pragma once
// Configuration of segmap-simulate: the town, the drive, the sensor, the odometry.
// Every default lives here once; configs/sim/*.yaml override some of them.

#include <cstdint>
#include <string>

#include "segmap/config/fields.hpp"

namespace segmap::sim {

/// The procedural town: a grid of streets (axis aligned, irregular spacing) with blocks.
struct WorldConfig {
  int blocks_x = 4;
  int blocks_y = 4;
  double block_min_m = 70.0;
  double block_max_m = 110.0;
  double road_width_m = 12.0;
  double sidewalk_width_m = 3.0;
  double curb_height_m = 0.15;
  double margin_m = 80.0;
  double terrain_amplitude_m = 1.5;
  double terrain_wavelength_m = 350.0;
  double park_fraction = 0.15;
  double building_min_height_m = 5.0;
  double building_max_height_m = 24.0;
  double building_gap_prob = 0.25;
  double parked_cars_per_100m = 2.5;
  double tree_spacing_m = 6.0;
  double tree_prob = 0.9;
  double pole_spacing_m = 32.0;
  double fence_prob = 0.5;
  double front_yard_prob = 0.8;
  double hedge_prob = 0.7;
  double canopy_density = 0.9;
  double hedge_density = 0.9;
  double clutter_per_100m = 8.0;

  template <class V>
  void visit(V& v) {
    v.field("blocks_x", blocks_x, "Blocks along x (streets: blocks_x + 1).", {1, 40});
    v.field("blocks_y", blocks_y, "Blocks along y.", {1, 40});
    v.field("block_min_m", block_min_m, "Smallest street spacing (centre to centre) [m].", {40, 400});
    v.field("block_max_m", block_max_m, "Largest street spacing [m].", {40, 400});
    v.field("road_width_m", road_width_m, "Carriageway width: two lanes plus parking lanes [m].", {8, 30});
    v.field("sidewalk_width_m", sidewalk_width_m, "Sidewalk width [m].", {1, 8});
    v.field("curb_height_m", curb_height_m, "Sidewalk height above the road [m].", {0, 0.4});
    v.field("margin_m", margin_m, "Open terrain around the town [m].", {0, 500});
    v.field("terrain_amplitude_m", terrain_amplitude_m, "Amplitude of the gentle terrain slopes [m].", {0, 20});
    v.field("terrain_wavelength_m", terrain_wavelength_m, "Wavelength of the terrain slopes [m].", {50, 5000});
    v.field("park_fraction", park_fraction, "Fraction of blocks that are parks (trees, no buildings).", {0, 1});
    v.field("building_min_height_m", building_min_height_m, "Lowest building [m].", {2, 100});
    v.field("building_max_height_m", building_max_height_m, "Tallest building [m].", {2, 150});
    v.field("building_gap_prob", building_gap_prob, "Chance of a gap (yard, fence) after a building.", {0, 1});
    v.field("parked_cars_per_100m", parked_cars_per_100m, "Parked cars per 100 m of curb.", {0, 20});
    v.field("tree_spacing_m", tree_spacing_m, "Spacing of street-tree slots [m].", {3, 200});
    v.field("tree_prob", tree_prob, "Chance that a tree slot holds a tree.", {0, 1});
    v.field("pole_spacing_m", pole_spacing_m, "Spacing of street lights [m].", {5, 500});
    v.field("fence_prob", fence_prob, "Chance that a gap between buildings is fenced or walled.", {0, 1});
    v.field("front_yard_prob", front_yard_prob,
            "Chance that a building stands 4-9 m back behind a front yard (lawn, hedge or low fence, bushes, a tree).", {0, 1});
    v.field("hedge_prob", hedge_prob, "Chance that a front yard or a park is lined by a hedge.", {0, 1});
    v.field("canopy_density", canopy_density,
            "Mean share of the beams through the middle of a tree canopy that return from it; the rest pass "
            "through the foliage (varies by +-0.1 per tree).", {0, 1});
    v.field("hedge_density", hedge_density, "Share of the beams through a hedge or bush that return from it.", {0, 1});
    v.field("clutter_per_100m", clutter_per_100m, "Street clutter (bins, benches, bollards, bicycles, signs) per 100 m of sidewalk.",
            {0, 50});
  }
};

/// What changes between visits.
struct TrafficConfig {
  double change_period_s = 30.0;
  double parked_vanish_prob = 0.03;
  double parked_move_prob = 0.03;
  int moving_cars = 8;
  double moving_speed_mps = 9.0;

  template <class V>
  void visit(V& v) {
    v.field("change_period_s", change_period_s,
            "Parked cars out of sensor range may change every this many seconds [s].", {1, 1e6});
    v.field("parked_vanish_prob", parked_vanish_prob, "Chance per change that a parked car leaves (or comes back).", {0, 1});
    v.field("parked_move_prob", parked_move_prob, "Chance per change that a parked car is re-parked elsewhere in its slot.", {0, 1});
    v.field("moving_cars", moving_cars, "Cars driving around the town (semantic id 252).", {0, 200});
    v.field("moving_speed_mps", moving_speed_mps, "Speed of the moving cars [m/s].", {1, 30});
  }
};

/// The ego drive along the streets (right-hand traffic).
struct DriveConfig {
  std::string pattern = "loops";
  std::string waypoints;
  double length_m = 3000.0;
  int loops = 3;
  int variant = 0;
  double speed_min_mps = 7.0;
  double speed_max_mps = 13.0;
  double turn_speed_mps = 5.0;
  double accel_mps2 = 1.5;
  double turn_radius_m = 9.0;
  double turn_transition_m = 8.0;
  double lane_offset_m = 1.75;

  template <class V>
  void visit(V& v) {
    v.choice("pattern", pattern, {"loops", "reverse", "waypoints"},
             "loops: revisits in the same direction (KITTI 00-like); reverse: loops driven again the other "
             "way (KITTI 08-like); waypoints: the intersections listed in 'waypoints'.");
    v.field("waypoints", waypoints,
            "For pattern waypoints: intersections 'i,j i,j ...' (0 <= i <= blocks_x), joined by the "
            "shortest legal route (no U-turns).");
    v.field("length_m", length_m, "Length of the drive for the loop patterns [m].", {50, 1e6});
    v.field("loops", loops, "Distinct loops the loop patterns revisit.", {1, 50});
    v.field("variant", variant, "Drive variant: another drive through the same town (added to the sequence number).", {0, 1000000});
    v.field("speed_min_mps", speed_min_mps, "Slowest cruising speed on a street [m/s].", {1, 40});
    v.field("speed_max_mps", speed_max_mps, "Fastest cruising speed on a street [m/s].", {1, 40});
    v.field("turn_speed_mps", turn_speed_mps, "Speed through turns [m/s].", {1, 40});
    v.field("accel_mps2", accel_mps2, "Acceleration and braking limit [m/s^2].", {0.1, 10});
    v.field("turn_radius_m", turn_radius_m, "Radius of the turns at intersections [m].", {2, 30});
    v.field("turn_transition_m", turn_transition_m,
            "Length over which the curvature ramps into and out of a turn [m]: the path is the lane's filleted "
            "polyline averaged over this length, so the yaw rate changes continuously as a car's steering makes it "
            "(at 5 m/s in turns, 8 m ramp it over 1.6 s). 0: the yaw rate jumps at a turn's ends, which no "
            "constant-velocity motion model (de-skewing, odometry prediction) can follow.",
            {0, 30});
    v.field("lane_offset_m", lane_offset_m, "Driving line right of the street centre [m].", {0, 10});
  }
};

/// Velodyne HDL-64E-like spinning LiDAR.
struct SensorConfig {
  int beams = 64;
  std::string layout = "hdl64";
  double fov_up_deg = 2.0;
  double fov_down_deg = -23.8;
  int azimuth_steps = 2170;
  double rate_hz = 10.0;
  double height_m = 1.8;
  double min_range_m = 2.5;
  double max_range_m = 120.0;
  double range_noise_m = 0.02;
  double dropout_prob = 0.02;
  double intensity_noise = 0.03;
  bool ego_mask = true;
  bool motion_distortion = true;

  template <class V>
  void visit(V& v) {
    v.field("beams", beams, "Lasers (rings).", {1, 256});
    v.choice("layout", layout, {"hdl64", "uniform"},
             "Beam elevations: hdl64 = two blocks of 32 (dense upper block, as the HDL-64E); uniform = evenly spaced.");
    v.field("fov_up_deg", fov_up_deg, "Elevation of the top beam [deg].", {-90, 90});
    v.field("fov_down_deg", fov_down_deg, "Elevation of the bottom beam [deg] (the HDL-64E's spec says -24.8; KITTI's lowest beam returns lie at -23.7).", {-90, 90});
    v.field("azimuth_steps", azimuth_steps, "Firings per revolution (the HDL-64E's spec at 10 Hz gives 2083; KITTI's scans hold up to 2159-2166 points per beam, so its spin is a little slower).", {16, 20000});
    v.field("rate_hz", rate_hz, "Revolutions per second (one scan each).", {1, 100});
    v.field("height_m", height_m, "Sensor height above the road [m] (KITTI documents 1.73; its scans put the road 1.8 m below the sensor).", {0.3, 10});
    v.field("min_range_m", min_range_m, "Returns closer than this are dropped (ego vehicle) [m].", {0, 50});
    v.field("max_range_m", max_range_m, "Maximum range [m].", {1, 1000});
    v.field("range_noise_m", range_noise_m, "Gaussian range noise, standard deviation [m].", {0, 1});
    v.field("dropout_prob", dropout_prob, "Base chance that a return is lost (more at grazing angles and long range).", {0, 1});
    v.field("intensity_noise", intensity_noise, "Gaussian intensity noise, standard deviation.", {0, 1});
    v.field("ego_mask", ego_mask, "Drop rays that hit the ego car's own roof and body (KITTI's lowest beams see little ahead and behind).");
    v.field("motion_distortion", motion_distortion,
            "Each firing leaves from the sensor's pose at its own time of the revolution, as a real spinning LiDAR "
            "moving with the vehicle, and its returns are written in the sensor frame of that instant. The "
            "revolution turns clockwise seen from above, starting behind the vehicle: a return at azimuth "
            "atan2(y, x) is fired at tau = 0.5 (1 - atan2(y, x) / pi) of the revolution, and the scan's pose "
            "(poses/XX.txt) is the sensor's at tau = 0.5, facing forward (KITTI's and KISS-ICP's convention; "
            "io::deskew_scan undoes it). When false every ray leaves from the scan's pose (no distortion).");
  }
};

/// Drifting odometry written to odometry/XX.txt. Rates are RMS errors over
/// `segment_m`-long stretches (KITTI's relative error metric, as RMS).
struct OdometryConfig {
  double translation_pct = 1.0;
  double rotation_deg_per_m = 0.005;
  double correlation_m = 500.0;
  double segment_m = 100.0;

  template <class V>
  void visit(V& v) {
    v.field("translation_pct", translation_pct, "RMS translation error over segment_m, % of distance.", {0, 50});
    v.field("rotation_deg_per_m", rotation_deg_per_m, "RMS heading error over segment_m, deg per metre.", {0, 1});
    v.field("correlation_m", correlation_m, "Distance over which the drift biases change [m].", {10, 1e6});
    v.field("segment_m", segment_m, "Segment length at which the rates hold [m].", {1, 10000});
  }
};

struct OutputConfig {
  int threads = 2;
  int max_scans = 0;
  bool labels = true;
  bool town_frame = false;

  template <class V>
  void visit(V& v) {
    v.field("threads", threads, "Ray-casting threads (the output does not depend on it).", {1, 64});
    v.field("max_scans", max_scans, "Write only the first N scans of the drive (0: all).", {0, 10000000});
    v.field("labels", labels, "Write SemanticKITTI labels/.");
    v.field("town_frame", town_frame,
            "Write poses/ and odometry/ in the town's frame instead of relative to the first scan (KITTI's "
            "convention), so that every drive through one town has its ground truth in the same frame.");
  }
};

struct SimConfig {
  int seed = 1;
  WorldConfig world;
  TrafficConfig traffic;
  DriveConfig drive;
  SensorConfig sensor;
  OdometryConfig odometry;
  OutputConfig output;

  template <class V>
  void visit(V& v) {
    v.field("seed", seed, "Seed of the town; the drive seed also mixes in sequence and drive.variant.", {0, 2147483647});
    v.section("world", world, "The procedural town.");
    v.section("traffic", traffic, "Parked cars that change between visits, moving cars.");
    v.section("drive", drive, "The ego vehicle's drive.");
    v.section("sensor", sensor, "The LiDAR.");
    v.section("odometry", odometry, "Drifting odometry (odometry/XX.txt).");
    v.section("output", output, "What is written and how.");
  }

  template <class R>
  void relations(R& r) const {
    r.ordered("world.block_min_m", world.block_min_m, "world.block_max_m", world.block_max_m);
    r.ordered("world.building_min_height_m", world.building_min_height_m, "world.building_max_height_m",
              world.building_max_height_m);
    r.ordered("drive.speed_min_mps", drive.speed_min_mps, "drive.speed_max_mps", drive.speed_max_mps);
    r.require(sensor.fov_down_deg < sensor.fov_up_deg, "sensor.fov_down_deg", sensor.fov_down_deg,
              "must be below sensor.fov_up_deg");
    r.require(sensor.min_range_m < sensor.max_range_m, "sensor.min_range_m", sensor.min_range_m,
              "must be below sensor.max_range_m");
    r.require(drive.turn_radius_m + drive.lane_offset_m <= world.block_min_m / 2 - 5, "drive.turn_radius_m",
              drive.turn_radius_m, "is too large: drive.turn_radius_m + drive.lane_offset_m must be at most "
              "world.block_min_m / 2 - 5");
    r.require(drive.lane_offset_m <= world.road_width_m / 2, "drive.lane_offset_m", drive.lane_offset_m,
              "puts the car off the road: it must be at most world.road_width_m / 2");
    r.require(drive.pattern != "waypoints" || !drive.waypoints.empty(), "drive.pattern", drive.pattern,
              "needs drive.waypoints, which is empty");
  }
};

/// Cross-field checks (ranges are checked by the config system); throws ConfigError.
void check(const SimConfig& cfg);

}  // namespace segmap::sim
