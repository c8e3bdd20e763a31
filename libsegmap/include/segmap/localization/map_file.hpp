#pragma once
// The persistent segment map: a versioned binary file that a later run (or another robot) can
// localize against. It records what described the segments, so that a map is never queried with
// descriptors of another kind, size, preprocessing or model. Format: docs/localization.md,
// "Map files".
//
//   magic "SEGMAPMF", u32 version (3), u32 header bytes, header (descriptor signature, counts,
//   flags, descriptor storage), with int8 storage the quantiser (per dimension f32 scale and zero
//   point, u64 values clamped), the map scans' poses, one record per segment (metadata, descriptor
//   as f32 or int8 codes, or none with a FAISS index, optionally points), the index part (u8 kind:
//   0 none, 1 FAISS IVF-SQ8; u64 bytes; FAISS's serialisation of the index, whose ids are the records'
//   order), u64 FNV-1a checksum of everything before it. Little endian (x86-64, aarch64). Versions 1
//   (float descriptors, the storage byte reserved) and 2 (no index part) still load.

#include <cstdint>
#include <filesystem>
#include <string>

#include "segmap/common/input_policy.hpp"
#include "segmap/common/types.hpp"
#include "segmap/description/segment_describer.hpp"
#include "segmap/recognition/segment_map.hpp"

namespace segmap::localization {

/// What a map file must satisfy, checked by localization::load_map_file before any query (policy::Invariant).
inline constexpr policy::Invariant kMapFileInvariants[] = {
    {"map.magic", "it is a segmap map file of a version this build reads", policy::Treatment::Error, "not a segmap map file|old format|map file version|no such file", "localization::load_map_file"},
    {"map.checksum", "it is whole and unchanged: its parts fit its size and its checksum matches", policy::Treatment::Error, "truncated map file|corrupt map file", "localization::load_map_file"},
    {"map.values", "scan poses are rigid transforms; centroids, times and descriptors are finite; an int8 quantiser is usable", policy::Treatment::Error, "is not a rigid transform|non-finite|quantiser", "localization::load_map_file"},
    {"map.describer", "its descriptor is the one the program describes with (model, size)", policy::Treatment::Error, "the map was described by|the map's descriptors have", "localization::load_map_file"},
};

/// The version written; versions 1 (float descriptors only), 2 (float or int8) and 3 (+ the index
/// part: a FAISS index) are read.
constexpr std::uint32_t kMapFileVersion = 3;

struct MapFile {
  description::DescriptorSignature descriptor;
  recognition::SegmentMap map;
  /// Poses of the scans that built the map, in the map's frame (evaluation: revisits); may be empty.
  PoseList scan_poses;
  bool with_points = false;  ///< the segments' points are stored
  bool int8_descriptors = false;  ///< the file stores int8 codes (else f32 descriptors or a FAISS index)
  bool faiss_index = false;       ///< the file stores the descriptors as a FAISS IVF-SQ8 index (version 3)
  std::string producer;      ///< free text, e.g. "segmap-localize map-query, sequence 00"
};

/// Writes `map`'s live segments atomically (temporary file + rename). With `with_points` the
/// segments' points are stored too (the map must keep them). The descriptors are stored as the map
/// holds them: its FAISS index (live entries only) when the map's index is approximate, int8 codes and
/// their quantiser when it is quantised, else f32 (an int8 map still below its int8_fit_size too), so
/// that the loaded map is the saved one. Throws OutputError naming the file.
void save_map_file(const std::filesystem::path& path, const recognition::SegmentMap& map,
                   const description::DescriptorSignature& descriptor, const PoseList& scan_poses = {}, bool with_points = false,
                   const std::string& producer = "");

/// Reads a map file into a map with `config` (points are kept when stored and config.keep_points).
/// The map's descriptor storage is config.descriptors': int8 codes of the file are kept as stored
/// by an int8 map (whatever its fit size) and decoded by a float map; f32 descriptors are quantised
/// by an int8 map as when it is built (from int8_fit_size entries). A FAISS index of the file is kept as the map's
/// index when config.index.type is faiss-ivf (or auto, with FAISS), else decoded into config.descriptors' exact
/// storage; the map's index is otherwise built with config.index (faiss-ivf: trained at once from exact_below
/// segments). Throws InputError with one line naming the file and the problem: not a map file, another version,
/// truncated, corrupt (checksum, quantiser, index part, a FAISS index FAISS rejects), non-finite values; and
/// ConfigError naming the file when it holds a FAISS index and this build has no FAISS.
MapFile load_map_file(const std::filesystem::path& path, const recognition::SegmentMapConfig& config = {});

/// Throws InputError when descriptors of `model` cannot be compared with the map's, naming both.
void check_map_descriptor(const std::filesystem::path& path, const description::DescriptorSignature& map,
                          const description::DescriptorSignature& model);

}  // namespace segmap::localization
