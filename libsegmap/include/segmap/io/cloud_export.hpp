#pragma once
// Point clouds and meshes to files for viewing (CloudCompare, MeshLab, pcl_viewer, Blender); their
// readers are point_cloud_file.hpp. Segments: every point coloured by its segment id (a fixed
// pseudo-random colour per id) and carrying the id as a scalar field.
//
//   .ply  binary little-endian: x y z (float), red green blue (uchar), segment (uint)
//   .pcd  PCD v0.7 binary: x y z (F), rgb (U, packed 0x00RRGGBB), label (U) -- PCL's PointXYZRGBL
// Meshes: binary little-endian PLY, vertex x y z (float) red green blue (uchar); face vertex_indices.

#include <array>
#include <cstdint>
#include <filesystem>
#include <vector>

#include <Eigen/Core>

namespace segmap::io {

struct ExportSegment {
  std::uint32_t id = 0;
  std::vector<Eigen::Vector3f> points;
};

/// The colour of a segment id (stable, well spread, never black).
std::array<std::uint8_t, 3> segment_color(std::uint32_t id);

/// Writes atomically; the format follows the extension (.ply or .pcd, case-insensitive).
/// Throws ConfigError on another extension and OutputError when writing fails.
void write_segments(const std::filesystem::path& path, const std::vector<ExportSegment>& segments);

/// Writes a mesh (description::Mesh: its vertices and triangles) atomically (write_file_atomic, which
/// creates missing parent folders) as binary little-endian PLY: vertex x y z (float) red green blue
/// (uchar); face vertex_indices (uchar count, uint indices). `colours` holds one colour per vertex,
/// or is empty for grey. Throws
/// OutputError naming the file when writing fails, when colours.size() is neither 0 nor the vertex
/// count, or when a triangle names a vertex that does not exist.
void write_mesh_ply(const std::filesystem::path& path, const std::vector<Eigen::Vector3f>& vertices,
                    const std::vector<std::array<std::uint32_t, 3>>& triangles,
                    const std::vector<std::array<std::uint8_t, 3>>& colours = {});

}  // namespace segmap::io
