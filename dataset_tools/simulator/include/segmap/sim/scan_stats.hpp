#pragma once
// Figures that compare simulated scans with real KITTI ones: points per scan, range
// histogram, ground returns, points per beam, intensity.

#include <array>
#include <cstddef>
#include <string>
#include <vector>

#include "segmap/io/kitti.hpp"

namespace segmap::sim {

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
};

ScanStats scan_stats(const io::Scan& scan);

/// Mean figures over several scans as text (one block, aligned columns).
std::string format_stats(const std::string& title, const std::vector<ScanStats>& scans);

}  // namespace segmap::sim
