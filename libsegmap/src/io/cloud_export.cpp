#include "segmap/io/cloud_export.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <string>

#include "segmap/common/error.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/io/binary.hpp"

namespace segmap::io {

std::array<std::uint8_t, 3> segment_color(std::uint32_t id) {
  // Golden-ratio hue steps, with saturation and value varied by further bits of a hash.
  std::uint32_t h = id * 2654435761u;
  h ^= h >> 16;
  const double hue = std::fmod(id * 0.618033988749895, 1.0) * 6.0;
  const double s = 0.55 + 0.45 * ((h & 0xFF) / 255.0);
  const double v = 0.65 + 0.35 * (((h >> 8) & 0xFF) / 255.0);
  const int i = static_cast<int>(hue) % 6;
  const double f = hue - std::floor(hue);
  const double p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
  double r = 0, g = 0, b = 0;
  switch (i) {
    case 0: r = v, g = t, b = p; break;
    case 1: r = q, g = v, b = p; break;
    case 2: r = p, g = v, b = t; break;
    case 3: r = p, g = q, b = v; break;
    case 4: r = t, g = p, b = v; break;
    default: r = v, g = p, b = q; break;
  }
  auto c = [](double x) { return static_cast<std::uint8_t>(std::lround(std::clamp(x, 0.0, 1.0) * 255.0)); };
  return {c(r), c(g), c(b)};
}

namespace {


std::size_t count_points(const std::vector<ExportSegment>& segments) {
  std::size_t n = 0;
  for (const auto& s : segments) n += s.points.size();
  return n;
}

std::string ply(const std::vector<ExportSegment>& segments) {
  const std::size_t n = count_points(segments);
  std::string out =
      "ply\nformat binary_little_endian 1.0\ncomment segmap segments, coloured by segment id\n"
      "element vertex " +
      std::to_string(n) +
      "\nproperty float x\nproperty float y\nproperty float z\n"
      "property uchar red\nproperty uchar green\nproperty uchar blue\nproperty uint segment\nend_header\n";
  out.reserve(out.size() + n * 19);
  for (const auto& s : segments) {
    const auto rgb = segment_color(s.id);
    for (const auto& p : s.points) {
      append_bytes(out, p.x());
      append_bytes(out, p.y());
      append_bytes(out, p.z());
      append_bytes(out, rgb[0]);
      append_bytes(out, rgb[1]);
      append_bytes(out, rgb[2]);
      append_bytes(out, s.id);
    }
  }
  return out;
}

std::string pcd(const std::vector<ExportSegment>& segments) {
  const std::size_t n = count_points(segments);
  std::string out =
      "# .PCD v0.7 - segmap segments, coloured by segment id\nVERSION 0.7\nFIELDS x y z rgb label\n"
      "SIZE 4 4 4 4 4\nTYPE F F F U U\nCOUNT 1 1 1 1 1\nWIDTH " +
      std::to_string(n) + "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + std::to_string(n) + "\nDATA binary\n";
  out.reserve(out.size() + n * 20);
  for (const auto& s : segments) {
    const auto c = segment_color(s.id);
    const std::uint32_t rgb = (static_cast<std::uint32_t>(c[0]) << 16) | (static_cast<std::uint32_t>(c[1]) << 8) | c[2];
    for (const auto& p : s.points) {
      append_bytes(out, p.x());
      append_bytes(out, p.y());
      append_bytes(out, p.z());
      append_bytes(out, rgb);
      append_bytes(out, s.id);
    }
  }
  return out;
}

std::string mesh_ply(const std::vector<Eigen::Vector3f>& vertices,
                     const std::vector<std::array<std::uint32_t, 3>>& triangles,
                     const std::vector<std::array<std::uint8_t, 3>>& colours) {
  std::string out =
      "ply\nformat binary_little_endian 1.0\ncomment segmap isosurface mesh\nelement vertex " +
      std::to_string(vertices.size()) +
      "\nproperty float x\nproperty float y\nproperty float z\n"
      "property uchar red\nproperty uchar green\nproperty uchar blue\nelement face " +
      std::to_string(triangles.size()) + "\nproperty list uchar uint vertex_indices\nend_header\n";
  out.reserve(out.size() + vertices.size() * 15 + triangles.size() * 13);
  const std::array<std::uint8_t, 3> grey = {190, 190, 190};
  for (std::size_t i = 0; i < vertices.size(); ++i) {
    const auto& v = vertices[i];
    const auto& rgb = colours.empty() ? grey : colours[i];
    append_bytes(out, v.x());
    append_bytes(out, v.y());
    append_bytes(out, v.z());
    for (std::uint8_t c : rgb) append_bytes(out, c);
  }
  for (const auto& t : triangles) {
    append_bytes(out, std::uint8_t{3});
    for (std::uint32_t v : t) append_bytes(out, v);
  }
  return out;
}

}  // namespace

void write_segments(const std::filesystem::path& path, const std::vector<ExportSegment>& segments) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char ch) { return std::tolower(ch); });
  std::string data;
  if (ext == ".ply")
    data = ply(segments);
  else if (ext == ".pcd")
    data = pcd(segments);
  else
    throw ConfigError("segment export: '" + path.string() + "' must end in .ply or .pcd");
  write_file_atomic(path, data.data(), data.size());
}

void write_mesh_ply(const std::filesystem::path& path, const std::vector<Eigen::Vector3f>& vertices,
                    const std::vector<std::array<std::uint32_t, 3>>& triangles,
                    const std::vector<std::array<std::uint8_t, 3>>& colours) {
  if (!colours.empty() && colours.size() != vertices.size())
    throw OutputError(path.string() + ": " + std::to_string(colours.size()) + " colours for " +
                      std::to_string(vertices.size()) + " mesh vertices (one per vertex, or none for grey)");
  // A face pointing past the vertex list would make the file unreadable for every viewer.
  for (const auto& t : triangles)
    for (std::uint32_t v : t)
      if (v >= vertices.size())
        throw OutputError(path.string() + ": triangle vertex index " + std::to_string(v) + " out of range (" +
                          std::to_string(vertices.size()) + " vertices)");
  const std::string data = mesh_ply(vertices, triangles, colours);
  write_file_atomic(path, data.data(), data.size());
}

}  // namespace segmap::io
