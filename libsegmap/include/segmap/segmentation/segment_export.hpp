#pragma once
// Segments to point-cloud files for viewing (CloudCompare, MeshLab, pcl_viewer): every
// point coloured by its segment id (a fixed pseudo-random colour per id) and carrying the
// id as a scalar field.
//
//   .ply  binary little-endian: x y z (float), red green blue (uchar), segment (uint)
//   .pcd  PCD v0.7 binary: x y z (F), rgb (U, packed 0x00RRGGBB), label (U) -- PCL's PointXYZRGBL

#include <array>
#include <cstdint>
#include <filesystem>
#include <vector>

#include <Eigen/Core>

namespace segmap::segmentation {

struct ExportSegment {
  std::uint32_t id = 0;
  std::vector<Eigen::Vector3f> points;
};

/// The colour of a segment id (stable, well spread, never black).
std::array<std::uint8_t, 3> segment_color(std::uint32_t id);

/// Writes atomically; the format follows the extension (.ply or .pcd, case-insensitive).
/// Throws ConfigError on another extension and OutputError when writing fails.
void write_segments(const std::filesystem::path& path, const std::vector<ExportSegment>& segments);

}  // namespace segmap::segmentation
