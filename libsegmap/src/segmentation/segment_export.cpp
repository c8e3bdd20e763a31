#include "segmap/segmentation/segment_export.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <string>

#include "segmap/common/error.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/io/binary.hpp"

namespace segmap::segmentation {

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
      io::append_bytes(out, p.x());
      io::append_bytes(out, p.y());
      io::append_bytes(out, p.z());
      io::append_bytes(out, rgb[0]);
      io::append_bytes(out, rgb[1]);
      io::append_bytes(out, rgb[2]);
      io::append_bytes(out, s.id);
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
      io::append_bytes(out, p.x());
      io::append_bytes(out, p.y());
      io::append_bytes(out, p.z());
      io::append_bytes(out, rgb);
      io::append_bytes(out, s.id);
    }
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
  io::write_file_atomic(path, data.data(), data.size());
}

}  // namespace segmap::segmentation
