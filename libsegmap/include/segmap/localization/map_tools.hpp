#pragma once
// Operations on whole map files (map_file.hpp), the library side of `segmap-map`
// (docs/localization.md, "segmap-map: map files from the command line"):
//
//   load_map_as_stored  a map file with its descriptors as the file stores them (f32, int8 codes, FAISS index)
//   merge_map_files     several maps in one frame, each placed by a rigid transform (yaw about z, then a shift)
//   subset_map_file     the segments in a box, a time interval, of some sources
//   with_storage        the same map with its descriptors in another storage (f32, int8, FAISS IVF-SQ8)
//   summarize_map_file  counts, extents and sizes (segmap-map info)
//   write_centroids_ply, write_points_ply, write_segments_csv  exports for viewers and scripts
//
// Descriptors are re-encoded only where the storage changes: a subset keeps the input's codes
// (int8 codes and quantiser, or FAISS lists and codes) as stored; merging and converting build the
// output store from the decoded descriptors (int8: a quantiser fitted to all of them; FAISS: an
// IVF-SQ8 index trained on all of them).

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "segmap/common/types.hpp"
#include "segmap/localization/map_file.hpp"
#include "segmap/recognition/segment_map.hpp"

namespace segmap::localization {

/// The shortest text that reads back to the same value, in plain decimals for ordinary magnitudes
/// (2000, 0.1, 1e-07): placements, CSV values, messages.
std::string number_text(double x);
std::string number_text(float x);

/// How a map (file) holds its descriptors.
enum class DescriptorStorage { kF32, kInt8, kFaissIvf };

/// "f32", "int8", "faiss-ivf".
const char* storage_name(DescriptorStorage storage);
/// The storage named `name` (one of storage_name's); ConfigError naming `what` (e.g. "--storage") otherwise.
DescriptorStorage parse_storage(const std::string& name, const std::string& what);
/// The storage of a loaded map file (MapFile's flags).
DescriptorStorage storage_of(const MapFile& file);

/// The storage of a map written by merge or convert.
struct StorageOptions {
  DescriptorStorage storage = DescriptorStorage::kF32;
  /// faiss-ivf: inverted lists; 0 takes ApproximateIndexConfig's default (1024). FAISS trains at most
  /// segments / 39 of them (ApproximateIndexConfig::nlist).
  int nlist = 0;
};

/// Loads a map file with its descriptors as the file stores them and its points when it stores
/// them: int8 codes stay codes, f32 descriptors stay floats (in an int8-configured store that never
/// reaches its fit size, which holds and saves them as f32), a FAISS index stays the map's index (in a
/// build with FAISS; without, load_map_file's configuration error naming the file). For reading,
/// re-saving and converting, not for growing: the map's duplicate rule and index threshold are not a
/// localization run's. Every error of load_map_file comes through unchanged.
MapFile load_map_as_stored(const std::filesystem::path& path);

/// A rigid placement of a map in the merged frame: rotation by `yaw_deg` about z, then `translation`.
struct Placement {
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  double yaw_deg = 0.0;
  Pose pose() const;
};

/// "x,y,z,yaw_deg", each number the shortest text that reads back to it (e.g. "2000,0,0,90").
std::string format_placement(const Placement& placement);
/// `count` finite numbers separated by commas; ConfigError naming `what` and `expected` otherwise.
std::vector<double> parse_number_list(const std::string& text, std::size_t count, const std::string& what,
                                      const std::string& expected);
/// A placement "x,y,z,yaw_deg" [m, deg] (how a map, a drive or a database of map scans is placed in a shared
/// frame); ConfigError naming `what` unless four finite numbers with a shift within 1e7 m.
Placement parse_placement(const std::string& text, const std::string& what);
/// "FILE" or "FILE@x,y,z,yaw_deg": an argument that names an existing file is that file at the identity;
/// otherwise the text after its last '@' is the placement (parse_placement).
std::pair<std::filesystem::path, Placement> parse_placed_path(const std::string& argument);

/// One input of merge_map_files.
struct MergeInput {
  std::string name;       ///< for messages (the file's path)
  const MapFile* file = nullptr;
  Placement placement;
};

struct MergeOptions {
  bool drop_points = false;
  /// Unset: f32 when an input holds f32 descriptors, else the first input's storage.
  std::optional<StorageOptions> storage;
  std::string producer;   ///< the output's producer string
};

/// The inputs in one map, in input order: input i's live segments (in record order) moved by its
/// placement (centroids and stored points), renumbered 0 .. N - 1 across all inputs, with source i; its
/// scan poses, placed (T * pose), after those of the inputs before it. The descriptor signature is the
/// first input's; points are kept when every input stores them (and not drop_points). Throws InputError
/// naming both files and what differs when two inputs' descriptor signatures differ, and when there are
/// no inputs or more than 65536 (source is 16 bits).
MapFile merge_map_files(const std::vector<MergeInput>& inputs, const MergeOptions& options);

/// What subset_map_file keeps: every filter that is set must hold.
struct SubsetFilter {
  std::optional<Eigen::AlignedBox3d> box;             ///< centroid inside (bounds included)
  std::optional<std::pair<double, double>> time;      ///< time in [first, second]
  std::vector<std::uint16_t> sources;                 ///< source among these (empty: any)
  /// "box [0,0,0]..[10,10,5], time [0,20], source 1 or 2" (the filters set), for messages.
  std::string describe() const;
  bool accepts(const recognition::MapEntry& entry) const;
};

/// The segments of `file` that pass `filter`, with their ids, fields, points and descriptors as stored
/// (the same int8 codes and quantiser, or FAISS codes); the scan poses whose position lies in the box
/// when there is one, else all. Throws ConfigError on an empty box or time interval (min above max), and
/// InputError naming `name` and the filters when no segment passes.
MapFile subset_map_file(const MapFile& file, const SubsetFilter& filter, const std::string& name);

/// `map`'s live segments, in slot order, with their points, and their decoded descriptors in `options`'
/// storage: f32; int8, a quantiser fitted to all of them (DescriptorIndex::fit); faiss-ivf, an IVF-SQ8
/// index trained on all of them at once (ConfigError in a build without FAISS).
recognition::SegmentMap with_storage(const recognition::SegmentMap& map, const StorageOptions& options);
/// `file`'s map with_storage(options), and its storage flags set to what save_map_file will write.
void convert_storage(MapFile& file, const StorageOptions& options);

/// What segmap-map info reports of a loaded map file.
struct MapFileSummary {
  std::size_t segments = 0;
  std::size_t scan_poses = 0;
  std::size_t stored_points = 0;  ///< points stored with the segments (0 unless with_points)
  /// Over the live segments' centroids and times; empty for an empty map.
  std::optional<Eigen::AlignedBox3d> centroid_box;
  std::optional<std::pair<double, double>> time_range;
  std::map<std::uint16_t, std::size_t> sources;        ///< segments by source
  std::map<std::int16_t, std::size_t> classes;         ///< segments by semantic class (-1 unknown)
  std::size_t memory_bytes = 0;                        ///< SegmentMap::memory_bytes() as loaded
};
MapFileSummary summarize_map_file(const MapFile& file);
/// The format version of a map file that load_map_file has read (the u32 after the magic, in every version).
std::uint32_t read_map_file_version(const std::filesystem::path& path);


/// One vertex per live segment at its centroid: binary little-endian PLY with x y z (float), red green
/// blue (uchar, by semantic class), class (short), source (ushort), segment (uint, the id's low 32 bits).
/// Written atomically; OutputError naming the file.
void write_centroids_ply(const std::filesystem::path& path, const recognition::SegmentMap& map);
/// The stored points of every live segment, coloured by segment (io::write_segments: .ply or .pcd).
/// Throws InputError naming `name` when the map holds no points.
void write_points_ply(const std::filesystem::path& path, const recognition::SegmentMap& map, const std::string& name);
/// One row per live segment: id,x,y,z,frame,time,class,source,num_points,d0..d{D-1} (the decoded
/// descriptor values, shortest text that reads back to the same float). Written atomically.
void write_segments_csv(const std::filesystem::path& path, const recognition::SegmentMap& map);

}  // namespace segmap::localization
