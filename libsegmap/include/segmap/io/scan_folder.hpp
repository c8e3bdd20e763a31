#pragma once
// A folder of scan files as a scan source: .bin (KITTI's float32 x y z intensity records), .pcd and
// .ply files (io/point_cloud_file.hpp: fields by name, intensity and per-point time when present),
// sorted by file name, frame k the k-th file. Poses come from a trajectory file (KITTI or TUM
// format, one pose a scan in the same order), times from a times file (one time in seconds a
// line), else from a TUM trajectory's stamps, else none (10 Hz assumed).
//
// Defined in the segmap_pcl library (target segmap::pcl), as PCD and PLY are read through pcl::io.

#include <filesystem>
#include <string>

#include "segmap/common/input_policy.hpp"
#include "segmap/io/scan_source.hpp"

namespace segmap::io {

/// What a folder of scan files must satisfy, checked by io::open_scan_folder before any scan is read (policy::Invariant).
inline constexpr policy::Invariant kScanFolderInvariants[] = {
    {"folder.exists", "the folder exists and holds at least one `.bin`, `.pcd` or `.ply`", policy::Treatment::Error, "no such folder|no scan files", "io::open_scan_folder"},
    {"folder.regular", "every entry with a scan's extension is a regular file", policy::Treatment::Error, "is not a regular file", "io::open_scan_folder"},
    {"folder.bin_size", "a `.bin` scan's size is a multiple of 16 bytes", policy::Treatment::Error, "is not a multiple of 16", "io::open_scan_folder"},
    {"folder.count", "a trajectory or times file has one line for each scan", policy::Treatment::Error, "for the", "io::open_scan_folder"},
    {"folder.times", "the times are finite and strictly increase", policy::Treatment::Error, "times must increase|is not finite", "io::KittiSequence::from_source"},
};

struct ScanFolderConfig {
  /// Trajectory file (KITTI or TUM format, io/trajectory_file.hpp), one pose a scan; empty: no poses.
  std::string trajectory;
  /// auto, kitti or tum.
  std::string trajectory_format = "auto";
  /// Times file, one time in seconds a line, one a scan; empty: a TUM trajectory's stamps, or none.
  std::string times;
};

/// Indexes the folder: every regular file ending .bin, .pcd or .ply (case-insensitive), sorted by
/// name. Checked at open, before any scan is decoded, each an InputError naming the file: the folder
/// missing or without scans, an entry with a scan's extension that is not a regular file, a file that
/// cannot be opened, a .bin whose size is not a multiple of 16, a trajectory or times file with fewer
/// lines than scans (or more: a trajectory that does not belong), times that do not increase. 0-byte
/// scan files are counted (SourceDescription::empty_frames) and read as scans without points.
SourceDescription open_scan_folder(const std::filesystem::path& folder, const ScanFolderConfig& config = {});

}  // namespace segmap::io
