#pragma once
// Reading a dense point cloud file (PCD or PLY) through PCL's I/O (pcl::io), e.g. a prior map
// accumulated by another SLAM system (segmap-localize --map-cloud), and scans stored as PCD/PLY files
// (a folder of scans, io/scan_folder.hpp).
//
// Defined in the segmap_pcl library (target segmap::pcl), not in libsegmap: libpcl_io loads VTK,
// which only the programs that read such files should pay for. PCL stays out of this header.

#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "segmap/io/point_cloud2.hpp"
#include "segmap/io/scan_source.hpp"

namespace segmap::io {

struct PointCloudFile {
  std::vector<Eigen::Vector3f> points;  ///< finite points, in the file's order and frame
  std::size_t non_finite = 0;           ///< points with a NaN or infinite coordinate, dropped
  std::string format;                   ///< "pcd" or "ply"
};

/// Reads the x, y, z of every point of a .pcd or .ply file (ASCII or binary; extension
/// case-insensitive). Points with a non-finite coordinate are dropped and counted when
/// `drop_non_finite` (the caller reports the count), and are an error otherwise. Throws
/// InputError with one line naming the file: missing, not a regular file, unknown extension,
/// unreadable or corrupt (PCL's reader fails, e.g. a truncated file), no x/y/z fields, no points,
/// non-finite points (without `drop_non_finite`, or when no finite point is left).
PointCloudFile read_point_cloud_file(const std::filesystem::path& path, bool drop_non_finite = true);

/// A scan stored as a .pcd or .ply file (a folder of scans, io/scan_folder.hpp): every point with
/// x, y, z, intensity when the file has it, per-point time when it has one of
/// point_time_field_names() (io/point_cloud2.hpp's rules: fields by name, any datatype). Nothing is
/// dropped; per-point times relative to `options.stamp_s` (io/point_cloud2.hpp). Throws InputError
/// naming the file: missing, not a regular file, corrupt, no x/y/z.
RawScan read_point_cloud_scan(const std::filesystem::path& path, const PointCloud2Options& options = {});

/// What is wrong with a PCD or PLY file's header, read without PCL and without its points: an unknown
/// keyword, field lists of different lengths, no x y z, an unknown type or size, binary data shorter
/// than its points. "<path>: corrupt pcd file: ..." or "" when the header is sound.
std::string point_cloud_file_problem(const std::filesystem::path& path);

/// Writes a scan as a binary PCD file (x y z intensity float32, time float32 seconds when
/// `point_times` is not empty), through a temporary file renamed into place. Throws OutputError.
void write_pcd_scan(const std::filesystem::path& path, const PointCloud& points,
                    const std::vector<float>& point_times = {});

}  // namespace segmap::io
