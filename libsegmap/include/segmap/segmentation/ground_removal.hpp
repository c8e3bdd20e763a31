#pragma once
// Ground removal on one scan, in the sensor frame, robust to slopes and uneven roads.
//
// The x-y plane around the sensor is cut into square cells. In every cell a plane is
// fitted (PCA) to the lowest slab of points; the fit is a candidate ground when it is
// not steeper than `max_slope_deg`. Cells are then visited outwards from the sensor: a
// candidate is accepted when its height at the cell centre agrees with the ground
// predicted from the already visited neighbouring cells (within `max_step_m` plus what
// the slope allows over one cell); otherwise (a car roof, a wall, no points) the cell
// inherits the predicted ground. The prediction at the sensor is -sensor_height_m. A point
// is ground when it lies at most `height_above_ground_m` above its cell's ground.

#include <cstddef>
#include <cstdint>
#include <vector>

#include "segmap/common/types.hpp"

namespace segmap::segmentation {

struct GroundRemovalConfig {
  bool enabled = true;
  double cell_size_m = 1.0;
  double max_range_m = 50.0;
  double sensor_height_m = 1.73;
  double slab_thickness_m = 0.3;
  double max_slope_deg = 15.0;
  double max_step_m = 0.25;
  double height_above_ground_m = 0.15;
  int min_plane_points = 4;

  template <class V>
  void visit(V& v) {
    v.field("enabled", enabled, "Remove the ground before the scan enters the local map.");
    v.field("cell_size_m", cell_size_m, "Side of the square cells of local ground-plane fits [m].",
            {0.1, 20.0});
    v.field("max_range_m", max_range_m,
            "Cells cover this x-y range around the sensor; points beyond are never ground [m].", {1.0, 1000.0});
    v.field("sensor_height_m", sensor_height_m,
            "Height of the sensor above the ground under it (KITTI HDL-64E: 1.73) [m].", {-10.0, 100.0});
    v.field("slab_thickness_m", slab_thickness_m,
            "Points up to this height above a cell's lowest point are used for its plane fit [m].",
            {0.01, 5.0});
    v.field("max_slope_deg", max_slope_deg, "Steepest ground plane accepted [deg].", {0.0, 60.0});
    v.field("max_step_m", max_step_m,
            "Largest height jump between neighbouring cells' ground, beyond what the slope allows [m].",
            {0.0, 5.0});
    v.field("height_above_ground_m", height_above_ground_m,
            "Points at most this far above the local ground plane are ground [m].", {0.0, 5.0});
    v.field("min_plane_points", min_plane_points, "Points a cell's slab needs for a plane fit.", {3, 10000});
  }
};

/// Ground detection with its buffers kept between scans (no allocation per scan).
class GroundDetector {
 public:
  /// Throws ConfigError on an invalid config.
  explicit GroundDetector(const GroundRemovalConfig& config);
  /// 1 for ground points, 0 otherwise, one per point of `scan` (sensor frame). Valid until
  /// the next call.
  const std::vector<std::uint8_t>& detect(const PointCloud& scan);

  /// Ground of a cell: z = h + gx * (x - cx) + gy * (y - cy) around the cell centre.
  struct CellGround {
    double h = 0, gx = 0, gy = 0;
    bool known = false;
  };

 private:
  GroundRemovalConfig cfg_;
  int half_ = 0;
  std::vector<std::uint32_t> visit_;  // cells, nearest the sensor first
  std::vector<std::uint8_t> mask_;
  std::vector<long> cell_;
  std::vector<std::uint32_t> start_, order_, fill_;
  std::vector<float> zmin_;
  std::vector<CellGround> cand_, ground_;
};

/// One-off convenience: GroundDetector(config).detect(scan).
std::vector<std::uint8_t> detect_ground(const PointCloud& scan, const GroundRemovalConfig& config);

/// Confusion counts of a ground mask against SemanticKITTI labels (segmap::is_ground).
struct GroundScore {
  std::size_t true_positive = 0, false_positive = 0, false_negative = 0, true_negative = 0;
  double precision() const {
    const auto d = true_positive + false_positive;
    return d ? static_cast<double>(true_positive) / static_cast<double>(d) : 1.0;
  }
  double recall() const {
    const auto d = true_positive + false_negative;
    return d ? static_cast<double>(true_positive) / static_cast<double>(d) : 1.0;
  }
  GroundScore& operator+=(const GroundScore& o);
};
/// Points labelled unlabeled/outlier (ids 0 and 1) are not counted.
GroundScore score_ground(const std::vector<std::uint8_t>& mask, const std::vector<PointLabel>& labels);

}  // namespace segmap::segmentation
