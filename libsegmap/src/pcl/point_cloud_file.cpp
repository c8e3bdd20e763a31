// io/point_cloud_file.hpp: the one translation unit that includes PCL (segmap_pcl).
#include "segmap/io/point_cloud_file.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <exception>
#include <fstream>
#include <sstream>
#include <vector>
#include <system_error>

#include <pcl/PCLPointCloud2.h>
#include <pcl/common/io.h>
#include <pcl/console/print.h>
#include <pcl/conversions.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <unistd.h>

#include "segmap/io/atomic_file.hpp"
#include "segmap/common/error.hpp"
#include "segmap/common/printable.hpp"
#include "segmap/io/point_cloud2.hpp"

namespace segmap::io {

namespace fs = std::filesystem;

namespace {

// PCL prints its own diagnostics to stderr; our error names the file instead.
struct QuietPcl {
  pcl::console::VERBOSITY_LEVEL before = pcl::console::getVerbosityLevel();
  QuietPcl() { pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS); }
  ~QuietPcl() { pcl::console::setVerbosityLevel(before); }
  QuietPcl(const QuietPcl&) = delete;
  QuietPcl& operator=(const QuietPcl&) = delete;
};

// PCL's PCD reader crashes on some files that are no PCD at all (seen: a one-line text file), and
// reads a truncated binary one without complaint, so the header is parsed here first, without PCL:
// its keywords and their counts, x y z among the fields, known types and sizes, and for binary data
// a file that holds every point. Checked for every scan of a folder when it is opened.
std::string header_problem(const fs::path& path, const std::string& format) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return "cannot be opened";
  const auto file_size = fs::file_size(path);
  std::string line;
  std::size_t read = 0;
  auto next = [&]() {
    if (read >= 65536 || !std::getline(in, line)) return false;
    read += line.size() + 1;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    return true;
  };
  auto words = [](const std::string& l) {
    std::vector<std::string> w;
    std::istringstream is(l);
    for (std::string x; is >> x;) w.push_back(x);
    return w;
  };
  auto count_of = [](const std::string& w, unsigned long long& n) {
    if (w.empty() || w.size() > 12 || !std::all_of(w.begin(), w.end(), [](char c) { return c >= '0' && c <= '9'; }))
      return false;
    n = std::stoull(w);
    return true;
  };
  if (format == "ply") {
    if (!next() || line != "ply") return "not a PLY file (it does not start with 'ply')";
    std::string data;
    unsigned long long vertices = 0, row = 0;
    bool in_vertex = false, have_vertex = false, xyz[3] = {false, false, false}, fixed = true;
    while (next()) {
      const auto w = words(line);
      if (w.empty() || w[0] == "comment" || w[0] == "obj_info") continue;
      if (w[0] == "end_header") {
        if (data.empty()) return "no 'format' line in its header";
        if (!have_vertex) return "no 'element vertex' in its header";
        if (!(xyz[0] && xyz[1] && xyz[2])) return "the vertex element has no property x, y or z";
        if (data != "ascii" && fixed && file_size < read + vertices * row)
          return std::to_string(file_size - read) + " bytes of vertex data for " + std::to_string(vertices) +
                 " vertices of " + std::to_string(row) + " bytes (truncated?)";
        return "";
      }
      if (w[0] == "format") {
        if (w.size() < 2 || (w[1] != "ascii" && w[1] != "binary_little_endian" && w[1] != "binary_big_endian"))
          return "unknown format line '" + printable(line, 40) + "'";
        data = w[1];
      } else if (w[0] == "element") {
        if (w.size() < 3 || !count_of(w[2], vertices)) return "bad element line '" + printable(line, 40) + "'";
        in_vertex = w[1] == "vertex";
        if (in_vertex) {
          have_vertex = true;
          row = 0;
        }
      } else if (w[0] == "property") {
        if (!in_vertex) continue;
        if (w.size() >= 2 && w[1] == "list") {
          fixed = false;
          continue;
        }
        static const std::pair<const char*, int> types[] = {
            {"char", 1},   {"uchar", 1},  {"int8", 1},    {"uint8", 1},   {"short", 2},  {"ushort", 2},
            {"int16", 2},  {"uint16", 2}, {"int", 4},     {"uint", 4},    {"int32", 4},  {"uint32", 4},
            {"float", 4},  {"float32", 4}, {"double", 8}, {"float64", 8}};
        int size = 0;
        for (const auto& [name, bytes] : types)
          if (w.size() == 3 && w[1] == name) size = bytes;
        if (size == 0) return "bad property line '" + printable(line, 40) + "'";
        row += static_cast<unsigned long long>(size);
        for (int a = 0; a < 3; ++a)
          if (w[2] == std::string(1, char('x' + a))) xyz[a] = true;
      } else {
        return "unknown header line '" + printable(line, 40) + "'";
      }
    }
    return "no 'end_header' line";
  }
  std::vector<std::string> fields, sizes, types, counts;
  unsigned long long width = 0, height = 1, points = 0;
  bool have_width = false, have_points = false;
  while (next()) {
    if (line.empty() || line[0] == '#') continue;
    auto w = words(line);
    if (w.empty()) continue;
    const std::string key = w[0];
    w.erase(w.begin());
    if (key == "FIELDS") fields = w;
    else if (key == "SIZE") sizes = w;
    else if (key == "TYPE") types = w;
    else if (key == "COUNT") counts = w;
    else if (key == "WIDTH") {
      if (w.size() != 1 || !count_of(w[0], width)) return "bad WIDTH line '" + printable(line, 40) + "'";
      have_width = true;
    } else if (key == "HEIGHT") {
      if (w.size() != 1 || !count_of(w[0], height)) return "bad HEIGHT line '" + printable(line, 40) + "'";
    } else if (key == "POINTS") {
      if (w.size() != 1 || !count_of(w[0], points)) return "bad POINTS line '" + printable(line, 40) + "'";
      have_points = true;
    } else if (key == "VERSION" || key == "VIEWPOINT") {
    } else if (key == "DATA") {
      if (fields.empty()) return "not a PCD file (no FIELDS before DATA)";
      if (w.size() != 1 || (w[0] != "ascii" && w[0] != "binary" && w[0] != "binary_compressed"))
        return "unknown DATA kind '" + printable(line, 40) + "'";
      if (sizes.size() != fields.size() || types.size() != fields.size() || (!counts.empty() && counts.size() != fields.size()))
        return "FIELDS, SIZE, TYPE and COUNT name different numbers of fields";
      for (const char* c : {"x", "y", "z"})
        if (std::find(fields.begin(), fields.end(), c) == fields.end()) return std::string("no field '") + c + "' (needs x, y, z)";
      unsigned long long step = 0;
      for (std::size_t f = 0; f < fields.size(); ++f) {
        unsigned long long size = 0, count = 1;
        if (!count_of(sizes[f], size) || (size != 1 && size != 2 && size != 4 && size != 8))
          return "field '" + printable(fields[f], 20) + "' has SIZE " + printable(sizes[f], 20);
        if (types[f] != "F" && types[f] != "I" && types[f] != "U")
          return "field '" + printable(fields[f], 20) + "' has an unknown TYPE " + printable(types[f], 20);
        if (!counts.empty() && (!count_of(counts[f], count) || count == 0))
          return "field '" + printable(fields[f], 20) + "' has COUNT " + printable(counts[f], 20);
        step += size * count;
      }
      if (!have_width) return "no WIDTH line";
      if (have_points && points != width * height)
        return "POINTS " + std::to_string(points) + " is not WIDTH x HEIGHT = " + std::to_string(width * height);
      if (w[0] == "binary" && file_size < read + width * height * step)
        return std::to_string(file_size - read) + " bytes of point data for " + std::to_string(width * height) +
               " points of " + std::to_string(step) + " bytes (truncated?)";
      return "";
    } else {
      return "not a PCD file (unknown header line '" + printable(line, 40) + "')";
    }
  }
  return "not a PCD file (no DATA line in its header)";
}

}  // namespace

std::string point_cloud_file_problem(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  const std::string format = ext == ".ply" ? "ply" : "pcd";
  const std::string p = header_problem(path, format);
  return p.empty() ? p : path.string() + ": corrupt " + format + " file: " + p;
}

namespace {

// The file's extension as a format ("pcd" or "ply"); throws on anything else.
std::string point_cloud_format(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  if (ext == ".pcd") return "pcd";
  if (ext == ".ply") return "ply";
  throw InputError(path.string() + ": unknown point cloud extension '" + path.extension().string() +
                   "' (expected .pcd or .ply)");
}

// Reads the file into PCL's field-described blob, with every check that does not depend on the fields.
pcl::PCLPointCloud2 load_blob(const fs::path& path, const std::string& format) {
  const std::string name = path.string();
  io::require_regular_file(path);
  if (const std::string p = header_problem(path, format); !p.empty())
    throw InputError(name + ": corrupt " + format + " file: " + p);
  pcl::PCLPointCloud2 blob;
  int rc = -1;
  try {
    QuietPcl quiet;
    rc = format == "pcd" ? pcl::io::loadPCDFile(name, blob) : pcl::io::loadPLYFile(name, blob);
  } catch (const std::exception& e) {
    throw InputError(name + ": unreadable " + format + " file (" + e.what() + ")");
  }
  if (rc < 0)
    throw InputError(name + ": unreadable or corrupt " + format + " file (PCL's reader failed, code " +
                     std::to_string(rc) + "; truncated?)");
  // The fields' data must be all there (a PLY reader may stop early without failing).
  const std::size_t expected = std::size_t(blob.width) * blob.height * blob.point_step;
  if (blob.data.size() < expected)
    throw InputError(name + ": corrupt " + format + " file (" + std::to_string(blob.data.size()) + " bytes of point "
                     "data for " + std::to_string(std::size_t(blob.width) * blob.height) + " points; truncated?)");
  return blob;
}

}  // namespace

PointCloudFile read_point_cloud_file(const fs::path& path, bool drop_non_finite) {
  const std::string name = path.string();
  PointCloudFile out;
  out.format = point_cloud_format(path);
  pcl::PCLPointCloud2 blob = load_blob(path, out.format);
  for (const char* f : {"x", "y", "z"})
    if (pcl::getFieldIndex(blob, f) < 0)
      throw InputError(name + ": the " + out.format + " file has no field '" + f + "' (needs x, y, z)");
  // Before the conversion: PCL 1.13's fromPCLPointCloud2 takes &cloud[0] of an empty cloud (undefined
  // behaviour, found by UBSan).
  if (std::size_t(blob.width) * blob.height == 0) throw InputError(name + ": the point cloud is empty (0 points)");
  pcl::PointCloud<pcl::PointXYZ> cloud;
  {
    QuietPcl quiet;
    pcl::fromPCLPointCloud2(blob, cloud);
  }
  if (cloud.empty()) throw InputError(name + ": the point cloud is empty (0 points)");
  out.points.reserve(cloud.size());
  for (const pcl::PointXYZ& p : cloud) {
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) out.points.emplace_back(p.x, p.y, p.z);
    else ++out.non_finite;
  }
  if (out.non_finite > 0 && !drop_non_finite)
    throw InputError(name + ": " + std::to_string(out.non_finite) + " of " + std::to_string(cloud.size()) +
                     " points have a non-finite coordinate (NaN or infinite)");
  if (out.points.empty())
    throw InputError(name + ": no finite point (all " + std::to_string(cloud.size()) +
                     " points have a NaN or infinite coordinate)");
  return out;
}

RawScan read_point_cloud_scan(const fs::path& path, const PointCloud2Options& options) {
  const std::string format = point_cloud_format(path);
  const pcl::PCLPointCloud2 blob = load_blob(path, format);
  PointCloud2View view;
  view.height = blob.height;
  view.width = blob.width;
  view.point_step = blob.point_step;
  view.row_step = blob.row_step;
  view.is_bigendian = blob.is_bigendian;
  for (const pcl::PCLPointField& f : blob.fields)
    view.fields.push_back({f.name, f.offset, f.datatype, f.count});
  view.data = blob.data.data();
  // PCL's readers may leave padding after the last row; only height * row_step bytes are points.
  view.data_size = std::min<std::size_t>(blob.data.size(), std::size_t(blob.height) * blob.row_step);
  return decode_point_cloud2(view, path.string(), options);
}

void write_pcd_scan(const fs::path& path, const PointCloud& points, const std::vector<float>& point_times) {
  const EncodedPointCloud2 enc = encode_point_cloud2(points, point_times);
  pcl::PCLPointCloud2 blob;
  blob.height = 1;
  blob.width = static_cast<std::uint32_t>(points.size());
  blob.point_step = enc.point_step;
  blob.row_step = enc.point_step * blob.width;
  blob.is_bigendian = false;
  blob.is_dense = false;
  for (const PointField2& f : enc.fields) {
    pcl::PCLPointField pf;
    pf.name = f.name;
    pf.offset = f.offset;
    pf.datatype = f.datatype;
    pf.count = f.count;
    blob.fields.push_back(pf);
  }
  blob.data = enc.data;
  // PCL writes the file itself; it goes to a temporary name in the same folder and is renamed.
  const fs::path tmp = path.string() + ".tmp-" + std::to_string(::getpid());
  int rc = -1;
  {
    QuietPcl quiet;
    pcl::PCDWriter writer;
    rc = writer.writeBinary(tmp.string(), blob);
  }
  std::error_code ec;
  if (rc < 0) {
    fs::remove(tmp, ec);
    throw OutputError(path.string() + ": cannot write the PCD file (PCL's writer failed, code " + std::to_string(rc) +
                      "; disk full or folder not writable?)");
  }
  fs::rename(tmp, path, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw OutputError(path.string() + ": cannot rename " + tmp.filename().string() + " into place: " + ec.message());
  }
}

}  // namespace segmap::io
