// io/point_cloud_file.hpp: the one translation unit that includes PCL (segmap_pcl).
#include "segmap/io/point_cloud_file.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <exception>
#include <fstream>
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

// PCL's PCD reader crashes on some files that are no PCD at all (seen: a one-line text file), so
// the header is checked first: a PCD file starts with comment lines and the header's keywords,
// and names FIELDS and DATA within its first 64 kB; a PLY file starts with "ply".
std::string header_problem(const fs::path& path, const std::string& format) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return "cannot be opened";
  std::string line;
  if (format == "ply") {
    std::getline(in, line);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    return line == "ply" ? "" : "not a PLY file (it does not start with 'ply')";
  }
  bool fields = false;
  std::size_t read = 0;
  while (read < 65536 && std::getline(in, line)) {
    read += line.size() + 1;
    if (line.empty() || line[0] == '#') continue;
    const std::string key = line.substr(0, line.find_first_of(" \t\r"));
    if (key == "FIELDS") fields = true;
    else if (key == "DATA") return fields ? "" : "not a PCD file (no FIELDS before DATA)";
    else if (key != "VERSION" && key != "SIZE" && key != "TYPE" && key != "COUNT" && key != "WIDTH" &&
             key != "HEIGHT" && key != "VIEWPOINT" && key != "POINTS")
      return "not a PCD file (unknown header line '" + line.substr(0, 40) + "')";
  }
  return "not a PCD file (no DATA line in its header)";
}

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
