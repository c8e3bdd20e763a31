#pragma once
// Scan Context (Kim and Kim, IROS 2018): a global scan descriptor, the baseline that
// SegMap is compared with. A scan becomes a rings x sectors polar image of the maximum
// point height per bin (sensor frame, heights offset so that empty bins are 0); the ring
// key (mean of each ring, rotation invariant) preselects candidates by a kd-tree-free
// brute force, then the column-shift distance (mean cosine distance of the non-empty
// sector columns, minimised over all shifts) ranks them. Like LocNet, it can only
// return the pose of a map scan (corrected by the yaw of the best shift).

#include <cstdint>
#include <filesystem>
#include <vector>

#include <Eigen/Core>

#include "segmap/common/types.hpp"

namespace segmap::localization {

/// The "fair second baseline": Scan Context's matched map pose refined by our point-to-point ICP
/// of the query scan onto the matched map scan (both voxel-downsampled), from the match's yaw.
struct ScanContextIcpConfig {
  bool enabled = true;
  double voxel_m = 1.0;
  double fine_voxel_m = 0.4;
  double max_range_m = 40.0;
  int coarse_iterations = 15;
  double coarse_correspondence_m = 4.0;
  int fine_iterations = 30;
  double fine_correspondence_m = 1.0;
  double min_inlier_fraction = 0.5;

  template <class V>
  void visit(V& v) {
    v.field("enabled", enabled,
            "Also report scancontext_icp: every Scan Context estimate refined by ICP against its map scan "
            "(read again from disk).");
    v.field("voxel_m", voxel_m,
            "Coarse stage: both scans are reduced to one point (the mean) per voxel of this side [m].", {0.05, 100.0});
    v.field("fine_voxel_m", fine_voxel_m, "Fine stage: the same with voxels of this side [m].", {0.05, 100.0});
    v.field("max_range_m", max_range_m, "Only points within this horizontal range enter ICP [m].", {1.0, 1000.0});
    v.field("coarse_iterations", coarse_iterations, "ICP iterations of the coarse stage.", {0, 1000});
    v.field("coarse_correspondence_m", coarse_correspondence_m,
            "Pairs farther apart are ignored in the coarse stage (a map scan is up to a lane or more away) [m].",
            {0.01, 100.0});
    v.field("fine_iterations", fine_iterations, "ICP iterations of the fine stage.", {1, 1000});
    v.field("fine_correspondence_m", fine_correspondence_m, "Pairs farther apart are ignored in the fine stage [m].",
            {0.01, 100.0});
    v.field("min_inlier_fraction", min_inlier_fraction,
            "The refinement is kept when at least this fraction of the query's points has a pair within the fine "
            "distance at the end; otherwise the estimate stays Scan Context's.",
            {0.0, 1.0});
  }
};

struct ScanContextConfig {
  int rings = 20;
  int sectors = 60;
  double max_range_m = 80.0;
  double height_offset_m = 2.0;
  int candidates = 10;
  double max_distance = 0.2;
  ScanContextIcpConfig icp;

  template <class V>
  void visit(V& v) {
    v.field("rings", rings, "Radial bins (published: 20).", {1, 1000});
    v.field("sectors", sectors, "Angular bins (published: 60).", {1, 3600});
    v.field("max_range_m", max_range_m, "Outer radius of the image [m] (published: 80).", {1.0, 1000.0});
    v.field("height_offset_m", height_offset_m,
            "Added to point heights so that ground returns are positive (sensor height) [m].", {-100.0, 100.0});
    v.field("candidates", candidates, "Map scans preselected by ring key (published: 10).", {1, 100000});
    v.field("max_distance", max_distance,
            "A match is accepted when its column-shift distance is at most this (0..1).", {0.0, 1.0});
    v.section("icp", icp, "Scan Context + ICP, the second baseline.");
  }
};

struct ScanContextDescriptor {
  Eigen::MatrixXf image;    ///< rings x sectors
  Eigen::VectorXf ring_key; ///< rings
};

ScanContextDescriptor make_scan_context(const PointCloud& points, const ScanContextConfig& config);

/// Column-shift distance in [0, 1] and the shift (in sectors) of `b` that best matches `a`.
double scan_context_distance(const ScanContextDescriptor& a, const ScanContextDescriptor& b, int* best_shift = nullptr);

struct ScanContextMatch {
  bool found = false;
  std::size_t map_index = 0;   ///< index into the database
  double distance = 1.0;
  double yaw_rad = 0.0;        ///< rotation of the query relative to the map scan about z
};

/// One point per voxel (the mean of its points) of the finite points within `max_range_m`
/// (horizontal) of the sensor, in order of first appearance.
std::vector<Eigen::Vector3f> voxel_downsample(const PointCloud& points, double voxel_m, double max_range_m);

struct ScanContextRefinement {
  Pose T_w_query = Pose::Identity();  ///< refined, or the match's pose when not kept
  bool refined = false;
  std::size_t inliers = 0, points = 0;
};
/// Refines a match: ICP of `query` (sensor-frame points) onto `map_scan` (the matched map scan's
/// sensor-frame points, pose `T_w_map`), starting from the match's yaw about z.
ScanContextRefinement refine_match_icp(const PointCloud& query, const PointCloud& map_scan, const Pose& T_w_map,
                                       double yaw_rad, const ScanContextIcpConfig& config);

class ScanContextDatabase {
 public:
  explicit ScanContextDatabase(ScanContextConfig config = {});
  /// Adds a map scan (sensor-frame points) with its pose; returns its index.
  std::size_t add(const PointCloud& points, const Pose& T_w_sensor);
  std::size_t add(ScanContextDescriptor descriptor, const Pose& T_w_sensor);
  std::size_t size() const { return poses_.size(); }
  const Pose& pose(std::size_t i) const { return poses_[i]; }
  const ScanContextDescriptor& descriptor(std::size_t i) const { return descriptors_[i]; }
  /// Best map scan for the query; found only when its distance is within max_distance.
  /// `allowed` (one flag per map scan, optional) excludes scans.
  ScanContextMatch query(const ScanContextDescriptor& q, const std::vector<std::uint8_t>& allowed = {}) const;
  /// The pose the baseline reports for a match: the map scan's pose turned by the match's yaw.
  Pose estimated_pose(const ScanContextMatch& m) const;
  const ScanContextConfig& config() const { return config_; }

 private:
  ScanContextConfig config_;
  std::vector<ScanContextDescriptor> descriptors_;
  PoseList poses_;
};

/// A database of map scans as a file, so that Scan Context can query maps whose scans are gone (the
/// maps of many towns): magic "SEGMAPSC", u32 version 1, u32 rings, u32 sectors, f64 max_range_m, f64
/// height_offset_m, u64 scans; per scan its pose (3 x 4 row-major f64), the image (rings x sectors f32,
/// row-major) and the ring key (rings f32); u64 FNV-1a 64 of every byte before it. Little endian;
/// written atomically (temporary file + rename). Throws OutputError naming the file.
void save_scan_context_database(const std::filesystem::path& path, const ScanContextDatabase& db);
/// Adds the scans of a saved database to `db`, each pose placed by `placement` (placement * pose).
/// Throws InputError naming the file: not a database, another version, truncated or too long, checksum
/// mismatch, a non-finite value, or images made with other rings, sectors, range or height offset than
/// db's config.
void append_scan_context_database(const std::filesystem::path& path, const Pose& placement, ScanContextDatabase& db);

}  // namespace segmap::localization
