#pragma once
// One simulated sequence: the town, the drive through it, the traffic, the drifting
// odometry, and the scans, each made on demand and depending only on its index.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "segmap/common/types.hpp"
#include "segmap/io/kitti.hpp"
#include "segmap/sim/config.hpp"
#include "segmap/sim/drive.hpp"
#include "segmap/sim/mesh.hpp"
#include "segmap/sim/sensor.hpp"
#include "segmap/sim/world.hpp"

namespace segmap::sim {

class RayCaster;
class Traffic;
struct ScanPattern;

struct ScanData {
  std::size_t frame = 0;
  PointCloud points;
  std::vector<PointLabel> labels;
};

/// Identifies what the simulator's code generates; part of the resume stamp. Bump it with
/// every change that changes the output for the same config.
constexpr const char* kGeneratorVersion = "2.1";

/// Seed of the drive, traffic and noise of `sequence` ("00", "01", ...; any text works).
std::uint64_t drive_seed(const SimConfig& cfg, const std::string& sequence);

/// KITTI sequence 00's calibration (P0..P3 and Tr), used for every simulated sequence.
io::Calibration kitti_calibration();

class Simulator {
 public:
  /// Builds the world, plans the drive and the traffic. Throws ConfigError on a bad config.
  Simulator(const SimConfig& cfg, const std::string& sequence);
  ~Simulator();
  Simulator(const Simulator&) = delete;
  Simulator& operator=(const Simulator&) = delete;

  const SimConfig& config() const { return cfg_; }
  const World& world() const { return world_; }
  const Drive& drive() const { return drive_; }
  const Traffic& traffic() const { return *traffic_; }
  /// Scans of the drive, or output.max_scans when that is smaller.
  std::size_t num_scans() const;
  /// Drifting odometry of the velodyne poses.
  PoseList odometry() const;
  /// Scan k in the sensor frame, points ordered like KITTI's (beam by beam from the top,
  /// azimuth counter-clockwise from the front). With sensor.motion_distortion each firing leaves
  /// from the sensor pose at its own time, drive().pose_at(times[k] + (tau - 0.5) / rate_hz) for its
  /// revolution fraction tau, and its points are in the sensor frame of that instant; otherwise
  /// every ray leaves from poses[k]. Not thread-safe; uses output.threads threads.
  void make_scan(std::size_t k, ScanData& out);
  /// The sensor pose at revolution fraction tau of scan k along the drive: pose_at(times[k] + (tau -
  /// 0.5) / rate_hz), the pose a firing at tau leaves from with motion distortion (tau = 0.5: poses[k]).
  Pose firing_pose(std::size_t k, double tau) const;
  /// The sensor's motion over the revolution of scan k, in its own frame: the pose at the revolution's
  /// end (tau = 1) in the frame of the pose at its start (tau = 0). Constant-velocity de-skewing with it
  /// is exact to millimetres where the drive's curvature is constant, not across a turn's entry or exit.
  Pose revolution_motion(std::size_t k) const;
  /// Object of a hit (for tests): semantic, instance and bounds.
  const ObjectInfo& object_of(unsigned layer, std::uint32_t primitive) const;
  /// One ray through the scene of the last scan made (for tests): the first surface hit.
  RayHit cast_ray(const Eigen::Vector3f& origin, const Eigen::Vector3f& dir, float tnear, float tfar) const;

 private:
  void update_scene(std::size_t k);
  SimConfig cfg_;
  std::uint64_t seed_ = 0;
  World world_;
  Drive drive_;
  std::unique_ptr<Traffic> traffic_;
  std::unique_ptr<RayCaster> caster_;
  std::unique_ptr<ScanPattern> pattern_;
  std::size_t epoch_ = static_cast<std::size_t>(-1);
  Mesh parked_mesh_, moving_mesh_;
  std::vector<ObjectInfo> parked_objects_, moving_objects_;
  // Per-ray scratch, reused between scans.
  std::vector<float> wx_, wy_, wz_, ox_, oy_, oz_, range_, intensity_;
  // Sensor pose of each firing (azimuth step) of the current scan, with motion distortion.
  std::vector<Eigen::Matrix3f> fire_R_;
  std::vector<Eigen::Vector3f> fire_o_;
  std::vector<std::uint32_t> label_;
};

}  // namespace segmap::sim
