#pragma once
// Reading a dense point cloud file (PCD or PLY) through PCL's I/O (pcl::io), e.g. a prior map
// accumulated by another SLAM system (segmap-localize --map-cloud). Only x, y, z are read.
//
// Defined in the segmap_pcl library (target segmap::pcl), not in libsegmap: libpcl_io loads VTK,
// which only the programs that read such files should pay for. PCL stays out of this header.

#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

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

}  // namespace segmap::io
