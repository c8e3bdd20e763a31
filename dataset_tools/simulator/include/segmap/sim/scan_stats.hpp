#pragma once
// Figures that compare simulated scans with real KITTI ones: points per scan, range
// histogram, ground returns, points per beam, intensity, the class mix of the returns and
// of the segments a single scan gives.

#include <array>
#include <cstddef>
#include <string>
#include <vector>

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

}  // namespace segmap::sim
