#pragma once
// LiDAR odometry from the scans alone, in the style of KISS-ICP (Vizzo et al., RA-L 2023): each scan
// is registered against a local voxel map of the recent scans.
//
// Per scan: the constant-velocity model predicts the pose; the scan is de-skewed with the predicted
// motion over its revolution (per-point times from the caller, or from the azimuth:
// io/scan_deskew.hpp); returns outside [min_range_m, max_range_m] are dropped; the scan is
// downsampled twice (one point per voxel of half the map's voxel for the map, one per 1.5 voxels
// for the registration); ICP with a Geman-McClure kernel registers the sparse scan against the map
// (point-to-plane against the map voxels' surface normals by default, KISS-ICP's point-to-point as an
// option), correspondences within 3 sigma, kernel sigma / 3, sigma the adaptive threshold
// (the RMS deviation of the registrations from the predictions so far); the map takes the dense
// scan at the new pose and drops voxels beyond max_range_m of the vehicle.
//
// Failures are counted and never give a non-finite pose: a scan with too few points, or a
// registration that does not converge, coasts on the prediction; a degenerate registration (the
// scan's surfaces do not constrain some direction of translation, e.g. a straight street between
// flat walls: the information sum n n^T of the matched voxels' surface normals has an eigenvalue
// below `degenerate_below` times its largest) keeps the prediction along those directions (ICP makes
// no update along them: solution remapping, Zhang et al., ICRA 2016).

#include <cstddef>
#include <string>
#include <vector>

#include "segmap/common/types.hpp"
#include "segmap/odometry/voxel_point_map.hpp"

namespace segmap::odometry {

struct LidarOdometryConfig {
  double voxel_size_m = 1.0;
  int max_points_per_voxel = 20;
  double min_range_m = 2.0;
  double max_range_m = 100.0;
  bool deskew = true;
  int deskew_retries = 0;
  double deskew_retry_m = 0.2;
  double revolution_s = 0.1;
  double initial_threshold_m = 2.0;
  double min_motion_m = 0.1;
  double fixed_threshold_m = 0.0;
  int max_iterations = 500;
  double convergence = 1e-4;
  int min_points = 100;
  double degenerate_below = 0.01;
  double vertical_correction_deg = 0.0;
  std::string metric = "point_to_plane";
  int threads = 2;

  template <class V>
  void visit(V& v) {
    v.field("voxel_size_m", voxel_size_m,
            "Voxel of the local map [m]; the map keeps the scan at half of it, ICP uses one point per 1.5 voxels. "
            "1.0: KISS-ICP's max_range / 100 for a 100 m sensor, which its authors found robust across sensors and "
            "environments.",
            {0.05, 10.0});
    v.field("max_points_per_voxel", max_points_per_voxel,
            "Points a map voxel keeps (the first ones); 20 as KISS-ICP: enough for the surface detail of a 1 m "
            "voxel, memory bounded.",
            {1, 255});
    v.field("min_range_m", min_range_m,
            "Returns closer than this are dropped before registration [m]: the vehicle's own body and mount; 2 m "
            "keeps a car's roof and bonnet out.",
            {0.0, 50.0});
    v.field("max_range_m", max_range_m,
            "Returns farther than this are dropped, and map voxels farther than this from the vehicle leave the "
            "map [m]; 100 m: the HDL-64E's useful range (sparse and noisy beyond), bounds the map's memory.",
            {1.0, 1000.0});
    v.field("deskew", deskew,
            "De-skew each scan with the predicted motion over its revolution before registration (the map then "
            "holds de-skewed scans). Needed for raw spinning-LiDAR scans; off for scans already compensated.");
    v.field("deskew_retries", deskew_retries,
            "When the registered motion moves a point at max_range_m by more than deskew_retry_m over the "
            "revolution against the motion the scan was de-skewed with (braking, a turn beginning: the constant "
            "velocity was wrong), de-skew it again with the registered motion and register again, at most this "
            "many times. 0 (KISS-ICP's single pass): with the yaw rate continuous, as a car's is, retries changed "
            "nothing measurable; they are for sensors on platforms that jerk, where they cut the worst step "
            "error at a jump of the yaw rate (docs/odometry.md, \"Per scan\").",
            {0, 10});
    v.field("deskew_retry_m", deskew_retry_m,
            "See deskew_retries [m]; 0.2: below it a retry re-de-skews with one registration's noise.",
            {0.0, 100.0});
    v.field("revolution_s", revolution_s,
            "Duration of one revolution (one scan) of the sensor [s]; 0.1 for a 10 Hz spinning LiDAR (KITTI).",
            {1e-4, 10.0});
    v.field("initial_threshold_m", initial_threshold_m,
            "Adaptive threshold sigma before any motion was seen [m]; 2.0 as KISS-ICP (correspondences within "
            "6 m: covers the first scans' unknown motion).",
            {0.01, 100.0});
    v.field("min_motion_m", min_motion_m,
            "A registration's deviation from the prediction enters the adaptive threshold only when larger than "
            "this [m] (standing still would shrink sigma to nothing); 0.1 as KISS-ICP.",
            {0.0, 10.0});
    v.field("fixed_threshold_m", fixed_threshold_m,
            "When positive, sigma is this fixed value instead of the adaptive threshold [m] (for ablations).",
            {0.0, 100.0});
    v.field("max_iterations", max_iterations,
            "ICP iterations before the registration counts as not converged (the scan then coasts on the "
            "prediction); 500 as KISS-ICP, which converges in 5-30 on driving data.",
            {1, 100000});
    v.field("convergence", convergence,
            "ICP stops when its update is smaller than this (norm of the twist: m and rad); 1e-4 as KISS-ICP.",
            {1e-12, 1.0});
    v.field("min_points", min_points,
            "Points (after downsampling) a scan needs to be registered; fewer coast on the prediction and leave "
            "the map as it is. 100: below that a 1.5 m grid holds too little of a street to fix six degrees of "
            "freedom.",
            {3, 100000000});
    v.field("degenerate_below", degenerate_below,
            "A direction of translation is degenerate when the matched surfaces' information along it is below "
            "this fraction of the largest (eigenvalues of the sum of n n^T over matched points' normals); the "
            "prediction is kept along it (ICP makes no update along it). 0.01: a street whose walls and ground "
            "leave one direction with a hundredth of the largest direction's information registers along it by "
            "a handful of facade details, which is where such registrations went wrong; 0 turns the check off.",
            {0.0, 1.0});
    v.field("vertical_correction_deg", vertical_correction_deg,
            "Rotate every return about the horizontal axis normal to its azimuth by this angle [deg] before "
            "anything else: KITTI's scans carry a vertical-angle miscalibration that KISS-ICP corrects with "
            "0.205; 0 leaves the scans as they are.",
            {-5.0, 5.0});
    v.choice("metric", metric, {"point_to_plane", "point_to_point"},
             "ICP residual. point_to_plane: the distance along the matched map voxel's surface normal, for the "
             "points matched to a voxel with a surface (the others are left out). point_to_point: KISS-ICP's. "
             "point_to_plane is the default because a scan's returns lie on rings and beam lines that move with "
             "the sensor, and point-to-point distances to them pull the estimate towards no motion (on a ray-cast "
             "street it stayed where it started; docs/odometry.md).");
    v.field("threads", threads,
            "Threads for the correspondence search (the result does not depend on it); 0: the hardware's.",
            {0, 256});
  }

  template <class R>
  void relations(R& r) const {
    r.require(min_range_m < max_range_m, "min_range_m", min_range_m,
              "must be below max_range_m (" + std::to_string(max_range_m) + ")");
  }
};

/// Why a scan's registration was not trusted (the pose then comes from the prediction).
enum class OdometryStatus { kRegistered, kTooFewPoints, kNotConverged, kDegenerate, kFirst };
const char* odometry_status_name(OdometryStatus s);

/// One scan's outcome.
struct OdometryResult {
  Pose pose = Pose::Identity();  ///< T_world_sensor at the scan's middle instant
  OdometryStatus status = OdometryStatus::kRegistered;
  int iterations = 0;
  std::size_t input_points = 0, map_points_added = 0, source_points = 0, correspondences = 0;
  double threshold_m = 0;  ///< sigma used
  /// Smallest over largest eigenvalue of the matched normals' information (1: every direction constrained).
  double condition = 1.0;
  int degenerate_directions = 0;
  int deskew_retries = 0;  ///< de-skewed and registered again with the registered motion
  double deskew_ms = 0, downsample_ms = 0, icp_ms = 0, map_ms = 0;
  double total_ms() const { return deskew_ms + downsample_ms + icp_ms + map_ms; }
};

/// Failures over the scans so far.
struct OdometryStats {
  /// `scans` counts every scan, the first (which starts the map) too; `registered` the scans whose
  /// registration was trusted in every direction.
  std::size_t scans = 0, registered = 0, too_few_points = 0, not_converged = 0, degenerate = 0;
  std::size_t iterations = 0, deskew_retries = 0;
  double min_condition = 1.0;
  /// "odometry: {scans: .., registered: .., too_few_points: .., not_converged: .., degenerate: .., ...}\n"
  std::string yaml() const;
};

class LidarOdometry {
 public:
  /// Throws ConfigError on a config out of range. `initial_pose` is the first scan's pose.
  explicit LidarOdometry(const LidarOdometryConfig& config = {}, const Pose& initial_pose = Pose::Identity());

  /// Registers the next scan, taken at `time_s` (seconds; must increase). `times` (may be null): the
  /// revolution fraction of every point (io/scan_deskew.hpp); null: from the azimuth. When
  /// `deskewed` is not null it receives the scan as registered: vertical correction and de-skewing
  /// with the predicted motion applied, range filtering and downsampling not, in the sensor frame. Throws InputError when the time
  /// does not increase or `times` has the wrong size.
  OdometryResult process(const PointCloud& points, double time_s, const std::vector<float>* times = nullptr,
                         PointCloud* deskewed = nullptr);

  const LidarOdometryConfig& config() const { return config_; }
  const PoseList& poses() const { return poses_; }
  const OdometryStats& stats() const { return stats_; }
  const VoxelPointMap& map() const { return map_; }
  /// The adaptive threshold sigma for the next scan [m].
  double threshold() const;

 private:
  LidarOdometryConfig config_;
  VoxelPointMap map_;
  PoseList poses_;
  std::vector<double> times_;
  Pose initial_;
  Eigen::Matrix<double, 6, 1> velocity_ = Eigen::Matrix<double, 6, 1>::Zero();  ///< twist per second
  double model_sse_ = 0;
  std::size_t model_samples_ = 0;
  OdometryStats stats_;
};

/// Voxel downsampling: the first point (in input order) of every voxel of side `voxel_m`.
std::vector<Eigen::Vector3d> voxel_downsample(const std::vector<Eigen::Vector3d>& points, double voxel_m);

/// Result of one ICP.
struct IcpResult {
  Pose pose = Pose::Identity();
  int iterations = 0;
  bool converged = false;
  std::size_t correspondences = 0;
  std::size_t plane_correspondences = 0;  ///< of the last iteration, matched to a voxel with a surface normal
  /// Sum of n n^T over the last iteration's correspondences whose voxel has a surface normal: how well the
  /// matched surfaces fix each direction of translation.
  Eigen::Matrix3d surface_information = Eigen::Matrix3d::Zero();
  /// Smallest over largest eigenvalue of surface_information (with degenerate_below > 0), and the
  /// directions below degenerate_below in the last iteration (kept at their initial value).
  double condition = 1.0;
  int weak_directions = 0;
  double last_update = 0;  ///< norm of the last Gauss-Newton update
};

/// ICP of `source` (sensor frame) against `map` from `initial`: correspondences within
/// `max_distance_m`, Geman-McClure kernel of scale `kernel_m`, Gauss-Newton on SE(3) until the update
/// is below `convergence` or `max_iterations`. Residuals point-to-point, or with `point_to_plane` the
/// distance along the matched voxel's surface normal, for the correspondences whose voxel has one (the
/// others are left out).
/// With `degenerate_below` > 0, a direction of translation whose surface information is below that
/// fraction of the largest gets no update (solution remapping: it stays at `initial`'s). The sums are
/// made in a fixed order, so the result does not depend on `threads`.
IcpResult register_scan(const std::vector<Eigen::Vector3d>& source, const VoxelPointMap& map, const Pose& initial,
                        double max_distance_m, double kernel_m, int max_iterations, double convergence, int threads,
                        bool point_to_plane = false, double degenerate_below = 0.0);

}  // namespace segmap::odometry
