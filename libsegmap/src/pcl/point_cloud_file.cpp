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

#include "segmap/common/error.hpp"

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

}  // namespace

PointCloudFile read_point_cloud_file(const fs::path& path, bool drop_non_finite) {
  const std::string name = path.string();
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) throw InputError(name + ": no such file");
  if (!fs::is_regular_file(st)) throw InputError(name + ": not a regular file");
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  PointCloudFile out;
  if (ext == ".pcd") out.format = "pcd";
  else if (ext == ".ply") out.format = "ply";
  else
    throw InputError(name + ": unknown point cloud extension '" + path.extension().string() +
                     "' (expected .pcd or .ply)");

  if (const std::string p = header_problem(path, out.format); !p.empty())
    throw InputError(name + ": corrupt " + out.format + " file: " + p);
  pcl::PCLPointCloud2 blob;
  int rc = -1;
  try {
    QuietPcl quiet;
    rc = out.format == "pcd" ? pcl::io::loadPCDFile(name, blob) : pcl::io::loadPLYFile(name, blob);
  } catch (const std::exception& e) {
    throw InputError(name + ": unreadable " + out.format + " file (" + e.what() + ")");
  }
  if (rc < 0)
    throw InputError(name + ": unreadable or corrupt " + out.format + " file (PCL's reader failed, code " +
                     std::to_string(rc) + "; truncated?)");
  // The fields' data must be all there (a PLY reader may stop early without failing).
  const std::size_t expected = std::size_t(blob.width) * blob.height * blob.point_step;
  if (blob.data.size() < expected)
    throw InputError(name + ": corrupt " + out.format + " file (" + std::to_string(blob.data.size()) + " bytes of point "
                     "data for " + std::to_string(std::size_t(blob.width) * blob.height) + " points; truncated?)");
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

}  // namespace segmap::io
