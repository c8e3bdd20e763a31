#pragma once
// The persistent segment map: a versioned binary file that a later run (or another robot) can
// localize against. It records what described the segments, so that a map is never queried with
// descriptors of another kind, size, preprocessing or model. Format: docs/localization.md,
// "Map files".
//
//   magic "SEGMAPMF", u32 version (2), u32 header bytes, header (descriptor signature, counts,
//   flags, descriptor storage), with int8 storage the quantiser (per dimension f32 scale and zero
//   point, u64 values clamped), the map scans' poses, one record per segment (metadata, descriptor
//   as f32 or int8 codes, optionally points), u64 FNV-1a checksum of everything before it. Little
//   endian (x86-64, aarch64). Version 1 (float descriptors, the storage byte reserved) still loads.

#include <cstdint>
#include <filesystem>
#include <string>

#include "segmap/common/types.hpp"
#include "segmap/description/segment_describer.hpp"
#include "segmap/recognition/segment_map.hpp"

namespace segmap::localization {

/// The version written; versions 1 (float descriptors only) and 2 are read.
constexpr std::uint32_t kMapFileVersion = 2;

struct MapFile {
  description::DescriptorSignature descriptor;
  recognition::SegmentMap map;
  /// Poses of the scans that built the map, in the map's frame (evaluation: revisits); may be empty.
  PoseList scan_poses;
  bool with_points = false;  ///< the segments' points are stored
  bool int8_descriptors = false;  ///< the file stores int8 codes (else f32 descriptors)
  std::string producer;      ///< free text, e.g. "segmap-localize map-query, sequence 00"
};

/// Writes `map`'s live segments atomically (temporary file + rename). With `with_points` the
/// segments' points are stored too (the map must keep them). The descriptors are stored as the map
/// holds them: int8 codes and their quantiser when it is quantised, else f32 (an int8 map still below
/// its int8_fit_size too), so that the loaded map is the saved one. Throws OutputError naming the file.
void save_map_file(const std::filesystem::path& path, const recognition::SegmentMap& map,
                   const description::DescriptorSignature& descriptor, const PoseList& scan_poses = {}, bool with_points = false,
                   const std::string& producer = "");

/// Reads a map file into a map with `config` (points are kept when stored and config.keep_points).
/// The map's descriptor storage is config.descriptors': int8 codes of the file are kept as stored
/// by an int8 map (whatever its fit size) and decoded by a float map; f32 descriptors are quantised
/// by an int8 map as when it is built (from int8_fit_size entries). Throws InputError with one line naming the file and the
/// problem: not a map file, another version, truncated, corrupt (checksum, quantiser), non-finite values.
MapFile load_map_file(const std::filesystem::path& path, const recognition::SegmentMapConfig& config = {});

/// Throws InputError when descriptors of `model` cannot be compared with the map's, naming both.
void check_map_descriptor(const std::filesystem::path& path, const description::DescriptorSignature& map,
                          const description::DescriptorSignature& model);

}  // namespace segmap::localization
