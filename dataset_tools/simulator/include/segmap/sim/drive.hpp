#pragma once
// Drives along the streets: routes between intersections (no U-turns), smooth paths
// in the right-hand lane with circular turns, a speed profile, and 10 Hz poses.

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "segmap/common/types.hpp"
#include "segmap/sim/config.hpp"
#include "segmap/sim/world.hpp"

namespace segmap::sim {

/// Intersection index (i, j).
using Node = Eigen::Vector2i;

/// A planar path of straight pieces and circular arcs, parametrised by arc length.
class Path {
 public:
  /// Path through the intersections `route` (consecutive nodes adjacent in the grid), in the
  /// lane `lane_offset` right of the street centre, turns filleted with `radius`. With `transition`
  /// > 0 the path is that polyline averaged over `transition` metres of arc length, so that its
  /// curvature ramps into and out of each turn (continuous, as a car's steering) instead of jumping.
  static Path through(const StreetGrid& grid, const std::vector<Node>& route, double lane_offset, double radius,
                      double transition = 0.0);

  double length() const { return cumulative_.empty() ? 0 : cumulative_.back(); }
  Eigen::Vector2d position(double s) const;
  double heading(double s) const;
  /// True where s lies on a turn.
  bool in_turn(double s) const;
  /// Index of the piece at s (turns and straights alternate with the route).
  std::size_t piece_at(double s) const;

 private:
  struct Piece {
    // line: p0 + a * u; arc: centre, incoming a, outgoing b
    Eigen::Vector2d p0 = Eigen::Vector2d::Zero(), a = Eigen::Vector2d::Zero(), b = Eigen::Vector2d::Zero(),
                    centre = Eigen::Vector2d::Zero();
    double length = 0, radius = 0;
    bool arc = false;
  };
  /// The filleted polyline itself, continued straight beyond its ends.
  Eigen::Vector2d raw_position(double s) const;
  std::vector<Piece> pieces_;
  std::vector<double> cumulative_;  // end arc length of each piece
  double transition_ = 0;
};

/// Shortest legal route from `from` (arriving with direction `heading_in`, or -1 for none)
/// to `to`, not starting with a U-turn and not arriving with direction `forbidden_arrival`.
/// Directions: 0 +x, 1 +y, 2 -x, 3 -y. Returns the nodes after `from`, ending with `to`.
std::vector<Node> plan_leg(const StreetGrid& grid, const Node& from, int heading_in, const Node& to,
                           int forbidden_arrival);
/// Direction from a to b (adjacent nodes).
int direction(const Node& a, const Node& b);

/// The route of a drive: the node list for the configured pattern.
std::vector<Node> plan_route(const StreetGrid& grid, const DriveConfig& cfg, std::uint64_t seed);
/// Parses "i,j i,j ..."; throws ConfigError naming the bad item or an intersection off the grid.
std::vector<Node> parse_waypoints(const std::string& text, const StreetGrid& grid);

struct Drive {
  std::vector<double> times;
  /// Velodyne pose in the world per scan.
  PoseList poses;
  /// Distance travelled at each scan [m].
  std::vector<double> distance;
  /// Path arc length at each scan [m].
  std::vector<double> arc;

  /// Velodyne pose in the world at any time t [s]: the path's pose at the arc length the speed profile
  /// reaches at t, on the terrain (poses[k] = pose_at(times[k])). Before the profile's start and after
  /// its end (the first and last scans' revolutions reach half a revolution beyond them) the vehicle
  /// goes on at its first and last speed, along the path where it goes on, else straight.
  Pose pose_at(double t) const;
  /// Arc length reached at time t [m] (negative before the start: the straight extrapolation).
  double arc_at(double t) const;

  // The continuous motion behind pose_at (set by plan_drive).
  Path path;
  Terrain terrain;
  double sensor_height_m = 0;
  /// Arc length the profile ends at [m]; profile step [m].
  double profile_end_m = 0, profile_ds_m = 0.5;
  /// Time [s] and speed [m/s] at arc length i * profile_ds_m.
  std::vector<double> profile_t, profile_v;
};

/// The ego drive: route -> path -> speed profile -> one pose per scan at sensor.rate_hz.
Drive plan_drive(const World& world, const DriveConfig& cfg, const SensorConfig& sensor, std::uint64_t seed);

/// Scans that come back within `radius` of a place passed more than `min_dt` earlier,
/// by heading difference: same direction (< 45 deg) or opposite (> 135 deg).
struct RevisitStats {
  std::size_t scans = 0, same_direction = 0, opposite = 0;
};
RevisitStats count_revisits(const Drive& drive, std::size_t num_scans, double radius = 5.0, double min_dt = 30.0);

}  // namespace segmap::sim
