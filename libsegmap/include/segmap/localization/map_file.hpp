#pragma once
// The persistent segment map: a versioned binary file that a later run (or another robot) can
// localize against. It records what described the segments, so that a map is never queried with
// descriptors of another kind, size, preprocessing or model. Format: docs/localization.md,
// "Map files".
//
//   magic "SEGMAPMF", u32 version (1), u32 header bytes, header (descriptor signature, counts,
//   flags), the map scans' poses, one record per segment (metadata, descriptor, optionally
//   points), u64 FNV-1a checksum of everything before it. Little endian (x86-64, aarch64).

#include <cstdint>
#include <filesystem>
#include <string>

#include "segmap/common/types.hpp"
#include "segmap/description/segment_describer.hpp"
#include "segmap/recognition/segment_map.hpp"

namespace segmap::localization {

constexpr std::uint32_t kMapFileVersion = 1;

struct MapFile {
  description::DescriptorSignature descriptor;
  recognition::SegmentMap map;
  /// Poses of the scans that built the map, in the map's frame (evaluation: revisits); may be empty.
  PoseList scan_poses;
  bool with_points = false;  ///< the segments' points are stored
  std::string producer;      ///< free text, e.g. "segmap-localize map-query, sequence 00"
};

/// Writes `map`'s live segments atomically (temporary file + rename). With `with_points` the
/// segments' points are stored too (the map must keep them). Throws OutputError naming the file.
void save_map_file(const std::filesystem::path& path, const recognition::SegmentMap& map,
                   const description::DescriptorSignature& descriptor, const PoseList& scan_poses = {}, bool with_points = false,
                   const std::string& producer = "");

/// Reads a map file into a map with `config` (points are kept when stored and config.keep_points).
/// Throws InputError with one line naming the file and the problem: not a map file, another
/// version, truncated, corrupt (checksum), non-finite values.
MapFile load_map_file(const std::filesystem::path& path, const recognition::SegmentMapConfig& config = {});

/// Throws InputError when descriptors of `model` cannot be compared with the map's, naming both.
void check_map_descriptor(const std::filesystem::path& path, const description::DescriptorSignature& map,
                          const description::DescriptorSignature& model);

}  // namespace segmap::localization
