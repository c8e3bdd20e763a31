#pragma once
// The procedural town: terrain, a grid of streets, and everything on it, as one
// static triangle mesh with an object table (semantic id, instance id, reflectivity).

#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "segmap/sim/config.hpp"
#include "segmap/sim/mesh.hpp"

namespace segmap::sim {

/// Gently sloped ground: a sum of long sinusoids.
struct Terrain {
  double amplitude = 0, wavelength = 300;
  double phase[4] = {0, 0, 0, 0};
  double height(double x, double y) const;
  Eigen::Vector2d gradient(double x, double y) const;
  static double height_fn(const void* self, double x, double y) {
    return static_cast<const Terrain*>(self)->height(x, y);
  }
};

/// A pose on the ground at (x, y) facing `heading`, z along the terrain normal.
Eigen::Isometry3d ground_pose(const Terrain& terrain, const Eigen::Vector2d& xy, double heading);

/// Streets along x = xs[i] and y = ys[j]; intersection (i, j) is at (xs[i], ys[j]).
struct StreetGrid {
  std::vector<double> xs, ys;
  Eigen::Vector2d node(int i, int j) const { return {xs[static_cast<std::size_t>(i)], ys[static_cast<std::size_t>(j)]}; }
  int nx() const { return static_cast<int>(xs.size()); }
  int ny() const { return static_cast<int>(ys.size()); }
};

/// One of the 5 car body styles, scaled.
struct CarShape {
  double length = 4.5, width = 1.8, body_height = 0.75, cabin_height = 0.6, cabin_length = 2.4;
  double cabin_shift = -0.2, clearance = 0.2, wheel_radius = 0.32, top_taper = 0.35;
};
CarShape random_car_shape(Rng& rng);
/// Adds a car standing on the ground frame `T` (x forward, z up).
void add_car(Mesh& mesh, const Eigen::Isometry3d& T, const CarShape& shape, std::uint32_t obj,
             std::vector<ObjectInfo>& objects);

/// A curb-side place where a car is parked at the start of the drive.
struct ParkingSlot {
  Eigen::Vector2d centre;
  double heading = 0;
  /// Free length along the curb around the car, for re-parking [m].
  double room = 0;
  CarShape shape;
  float reflectivity = 0.5f;
};

struct World {
  WorldConfig config;
  Terrain terrain;
  StreetGrid grid;
  std::vector<ObjectInfo> objects;
  Mesh mesh;
  std::vector<ParkingSlot> parking;
  /// Next unused instance id (ids 1..next_instance-1 are taken).
  std::uint32_t next_instance = 1;
  std::uint64_t seed = 0;

  std::uint16_t new_instance();
  std::uint32_t new_object(std::uint16_t semantic, float reflectivity, bool with_instance = true);
};

/// Builds the town of `seed`. Throws ConfigError when it would need more than 65535 instance ids.
World generate_world(const WorldConfig& config, std::uint64_t seed);

// Parts of generate_world, one file each.
void add_ground(World& w);
void add_buildings(World& w, Rng& rng);
void add_street_objects(World& w, Rng& rng);
void add_parking(World& w, Rng& rng);
/// A tree of one of three species (round-crowned, conifer, spreading), `scale` its age/size
/// (1: a mature street tree): trunk, branches, and a canopy that lets part of the beams through.
void add_tree(World& w, Rng& rng, const Eigen::Vector2d& xy, double scale);
/// Canopy of object `obj`: two nested irregular shells, each crossing of a shell surface passed
/// with surface_transmission(density, 4), so that `density` of the beams through the middle return.
void add_canopy(World& w, Rng& rng, const Eigen::Vector3d& centre, const Eigen::Vector3d& radii, double density,
                std::uint32_t obj);
/// Per-surface transmission such that a ray crossing `crossings` surfaces returns with probability `density`.
float surface_transmission(double density, int crossings);
void add_bush(World& w, Rng& rng, const Eigen::Vector2d& xy, double radius);
/// Hedge from a to b, `height` tall, of one object (partly transparent: world.hedge_density).
void add_hedge(World& w, Rng& rng, const Eigen::Vector2d& a, const Eigen::Vector2d& b, double height);
/// Fence (thin panel and posts, partly see-through) or wall from a to b on the ground; with
/// max_height > 0 always a fence between min_height and max_height (front-yard fences).
void add_fence(World& w, Rng& rng, const Eigen::Vector2d& a, const Eigen::Vector2d& b, double min_height = 0,
               double max_height = 0);
/// One piece of street clutter at `xy` on a surface `lift` above the terrain, `along` the street:
/// a bin, a bench, a row of bollards, a bicycle or a sign on a pole.
void add_clutter(World& w, Rng& rng, const Eigen::Vector2d& xy, const Eigen::Vector2d& along, double lift);
/// Lot area of block (i, j) inside its sidewalks.
Eigen::AlignedBox2d block_lot(const World& w, int i, int j);
bool is_park(const World& w, int i, int j);

}  // namespace segmap::sim
