#pragma once
// Figures that compare simulated scans with real KITTI ones: points per scan, range
// histogram, ground returns, points per beam, intensity, the class mix of the returns and
// of the segments a single scan gives; per segment of a single scan its shape, density, CNN grid
// occupancy and ground remnants, and per scan the noise of the raw points on planar patches.

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <utility>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "segmap/common/types.hpp"
#include "segmap/description/eigenvalue_features.hpp"
#include "segmap/description/preprocessing.hpp"
#include "segmap/io/kitti.hpp"

namespace segmap::segmentation {
struct SegmentationPipelineConfig;
}

namespace segmap::sim {

/// Classes of the realism table, by SemanticKITTI id.
enum class StatClass : std::uint8_t {
  kGround = 0,      ///< road, parking, sidewalk, other-ground, lane marking, terrain
  kBuilding,        ///< 50
  kVegetation,      ///< vegetation 70 and trunk 71
  kVehicle,         ///< cars, trucks, bicycles, ..., moving or parked
  kFence,           ///< 51
  kPoleSign,        ///< pole 80, traffic sign 81
  kOther,           ///< every other labelled class (other-structure, other-object, persons, ...)
  kUnlabelled,      ///< 0 unlabelled, 1 outlier
};
constexpr std::size_t kStatClasses = 8;
StatClass stat_class_of(std::uint16_t semantic);
const char* stat_class_name(StatClass c);

/// Range histogram bin edges [m]; the last bin is everything beyond.
constexpr std::array<double, 8> kRangeEdges = {0, 5, 10, 20, 30, 50, 80, 120};

struct ScanStats {
  std::size_t points = 0;
  std::array<std::size_t, kRangeEdges.size()> range_hist{};
  bool labelled = false;
  std::size_t ground_labelled = 0;
  /// Points below z = -1.73 + 0.25 m in the sensor frame (the road is near z = -1.73).
  std::size_t ground_geometric = 0;
  /// Points per beam, beams found from the scan order (KITTI's files hold one beam after
  /// another, each sweeping the azimuth counter-clockwise from the front).
  std::vector<std::size_t> ring_points;
  std::vector<float> intensity;  // all intensities, for percentiles
  double range_sum = 0;
  /// Returns per class (labelled scans only).
  std::array<std::size_t, kStatClasses> class_points{};
  /// Segments of this scan alone (segmented only when asked): count, and count by the
  /// majority class of their points (labelled scans).
  bool segmented = false;
  std::size_t segments = 0;
  std::array<std::size_t, kStatClasses> segment_classes{};
};

/// Figures of one scan; with `segmentation` also its segments: the scan alone through a
/// fresh pipeline (ground removal and clustering), the reportable segments after it.
ScanStats scan_stats(const io::Scan& scan, const segmentation::SegmentationPipelineConfig* segmentation = nullptr);

/// Mean figures over several scans as text (one block, aligned columns).
std::string format_stats(const std::string& title, const std::vector<ScanStats>& scans);

// ---------------------------------------------------------------------------------------------
// Segment-level statistics: every reportable segment of one scan segmented on its own.

/// Parameters of the segment and planar-patch figures.
struct SegmentStatsConfig {
  /// The CNN's input grid (the descriptor's defaults: 32 x 32 x 16, 0.1 m, aligned).
  description::PreprocessingConfig preprocessing;
  /// Cell side of the coarse grid whose occupied cells estimate a segment's surface [m].
  double surface_cell_m = 0.5;
  /// Cell side of the ground-height grid built from the scan's ground points [m].
  double ground_cell_m = 1.0;
  /// Farthest a cell's ground height is taken from when the cell under a point has no ground point [m].
  double ground_search_m = 3.0;
  /// A segment point this close above the ground under it (or below it) counts as a ground remnant [m].
  double near_ground_m = 0.3;
  /// Planar patches: cubic cells of this side over the raw points of the scan [m].
  double patch_cell_m = 0.5;
  /// Fewest raw points a patch needs.
  int patch_min_points = 10;
  /// A patch is planar when l3 < patch_max_ratio * l2 (eigenvalues of its covariance, descending).
  double patch_max_ratio = 0.1;
  /// ... and its points spread at least this far along the second axis, sqrt(l2) [m] (a single scan
  /// line is not a plane).
  double patch_min_spread_m = 0.08;
};

/// Where a segment's ground heights came from.
enum class GroundSource : std::uint8_t {
  kGroundPoints = 0,  ///< the scan's ground points (every point of the segment had some within reach)
  kLowestPoints,      ///< for some points, the lowest scan points around instead
  kNone,              ///< no point of the scan within reach for some points
};
const char* ground_source_name(GroundSource s);

/// Ground height under a world x-y: the median height of the ground points in the 1 m cell below, or
/// of the nearest cell that has ground points within the search distance; failing that, the lowest
/// of all scan points in the cells within that distance.
class GroundHeightGrid {
 public:
  GroundHeightGrid(const std::vector<Eigen::Vector3f>& ground_points, const std::vector<Eigen::Vector3f>& all_points,
                   double cell_m, double search_m);
  /// Height and its source; kNone (height NaN) when neither kind of point is within reach.
  std::pair<double, GroundSource> height_at(double x, double y) const;

 private:
  struct Cells;
  std::shared_ptr<const Cells> cells_;
};

/// Figures of one segment.
struct SegmentFeatures {
  std::string sequence;
  std::size_t frame = 0;
  std::uint32_t id = 0;
  std::size_t points = 0;       ///< points of the segment = active 0.1 m voxels of the local map
  std::size_t raw_returns = 0;  ///< returns that fell into those voxels (0 when unknown)
  double range_m = 0;           ///< distance from the sensor to the centroid (3D)
  double centroid_z_sensor_m = 0;  ///< height of the centroid in the sensor's frame
  /// Extents along the axes of the 3D PCA, major first, and along the vertical [m].
  double extent_pca1_m = 0, extent_pca2_m = 0, extent_pca3_m = 0, extent_z_m = 0;
  description::EigenvalueFeatures eigen;
  /// The CNN's input grid: occupied cells, their share of the grid, the voxel sides used and the
  /// share of the points that fell outside the grid (the centroid off the middle of the extent).
  std::size_t grid_occupied = 0;
  double grid_fraction = 0;
  Eigen::Vector3f grid_scale = Eigen::Vector3f::Zero();
  double grid_outside_fraction = 0;
  /// Surface estimate: occupied surface_cell_m cells x surface_cell_m^2 [m^2]; densities per m^2
  /// of it (voxels, raw returns) and voxels per metre of the major extent.
  double surface_m2 = 0;
  double voxels_per_m2 = 0, returns_per_m2 = 0, voxels_per_m = 0;
  /// Ground under the segment: the height of the ground point under the centroid in the sensor's
  /// frame, the share of the points
  /// within near_ground_m above the ground under each of them, and the lowest point's height
  /// above the ground under it. NaN where no ground height was found.
  double ground_z_sensor_m = 0;
  double near_ground_fraction = 0;
  double bottom_above_ground_m = 0;
  GroundSource ground_source = GroundSource::kNone;
  /// Majority of the voxel labels (labelled scans only): the semantic id, its class of the
  /// realism table and the share of the voxels that hold it; -1 / "" / NaN without labels.
  int majority_semantic = -1;
  std::string majority_class;
  double label_purity = 0;
};

/// Figures of one segment from its points (world frame, at least 3), the returns per point (empty:
/// unknown), the labels per point (empty: none), the sensor pose and the ground grid (null: no
/// ground figures). Throws InputError for fewer than 3 points.
SegmentFeatures segment_features(const std::vector<Eigen::Vector3f>& points, const std::vector<std::uint32_t>& returns,
                                 const std::vector<PointLabel>& labels, const Pose& T_w_sensor,
                                 const GroundHeightGrid* ground, const SegmentStatsConfig& config = {});

/// Kind of a planar patch by its normal: horizontal (within 15 deg of vertical: road, sidewalk,
/// roofs), vertical (within 15 deg of horizontal: walls, fences, car sides), inclined.
enum class PatchKind : std::uint8_t { kHorizontal = 0, kVertical, kInclined };
const char* patch_kind_name(PatchKind k);

/// A locally planar patch of raw points: the RMS distance of its points to their fitted plane,
/// i.e. the square root of the smallest eigenvalue of their covariance.
struct PlanarPatch {
  std::string sequence;
  std::size_t frame = 0;
  PatchKind kind = PatchKind::kHorizontal;
  double range_m = 0;  ///< sensor to the patch's centroid
  std::size_t points = 0;
  double rms_m = 0;
  double ratio = 0;  ///< l3 / l2
};

/// Planar patches of a scan's raw points (sensor frame): cubic cells of patch_cell_m with at least
/// patch_min_points points whose covariance passes the planarity test of the config.
/// `cells_tested` (optional) receives the number of cells with enough points.
std::vector<PlanarPatch> planar_patches(const PointCloud& points, const SegmentStatsConfig& config = {},
                                        std::size_t* cells_tested = nullptr);

/// Segment figures and planar patches of one scan.
struct SegmentScanStats {
  std::vector<SegmentFeatures> segments;
  std::vector<PlanarPatch> patches;
  std::size_t patch_cells_tested = 0;
  std::size_t ground_points = 0;
};

/// The scan alone through a fresh pipeline with `segmentation` at pose `T_w_sensor`, then the
/// figures of every reportable segment after it (pipe.segments()) and the planar patches of its
/// raw points. `sequence` only tags the rows.
SegmentScanStats segment_scan_stats(const io::Scan& scan, const Pose& T_w_sensor,
                                    const segmentation::SegmentationPipelineConfig& segmentation,
                                    const SegmentStatsConfig& config = {}, const std::string& sequence = "");

/// Fills the segments-per-scan rows of `stats` from segment_scan_stats' segments.
void add_segment_counts(const SegmentScanStats& segments, ScanStats& stats);

/// One numeric column of the segment CSV and of the summary.
struct SegmentColumn {
  const char* name;
  double (*get)(const SegmentFeatures&);
};
/// The numeric columns, in CSV order (after sequence, frame, segment_id).
const std::vector<SegmentColumn>& segment_columns();

/// CSV header and rows (one per segment): sequence, frame, segment_id, the numeric columns,
/// ground_source, majority_class, majority_semantic.
std::string segment_csv_header();
std::string segment_csv_row(const SegmentFeatures& f);
/// CSV of planar patches: sequence, frame, kind, range_m, points, rms_m, ratio.
std::string patch_csv_header();
std::string patch_csv_row(const PlanarPatch& p);

/// Markdown tables of median, p10 and p90 of every segment column over all segments and over those
/// whose centroid lies min_range..max_range from the sensor, and of the planar-patch RMS by kind.
std::string format_segment_summary(const std::string& title, const std::vector<SegmentFeatures>& segments,
                                   const std::vector<PlanarPatch>& patches, double min_range_m = 5.0,
                                   double max_range_m = 25.0);

}  // namespace segmap::sim
