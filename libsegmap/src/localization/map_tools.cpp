#include "segmap/localization/map_tools.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#include "segmap/common/error.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/io/binary.hpp"
#include "segmap/io/semantic_classes.hpp"
#include "segmap/io/cloud_export.hpp"

namespace segmap::localization {

namespace {

constexpr double kPi = 3.14159265358979323846;

// Segments gathered for a new map: entry i is described by column i.
struct Gathered {
  std::vector<recognition::MapSegment> segments;
  DescriptorMatrix descriptors;
};

// Appends `map`'s live segments (slot order) to `out`, moved by `T`, with their decoded descriptors;
// their points only with `points`. `renumber` gives them the ids out.segments.size(), ... and `source`
// (when set) replaces their source.
void gather(const recognition::SegmentMap& map, const Pose& T, bool points, bool renumber,
            std::optional<std::uint16_t> source, Gathered& out) {
  const Eigen::Index first = out.descriptors.cols();
  out.descriptors.conservativeResize(map.descriptor_dim(), first + Eigen::Index(map.size()));
  Eigen::Index col = first;
  for (std::uint32_t slot = 0; slot < map.slots(); ++slot) {
    if (!map.alive(slot)) continue;
    recognition::MapSegment s = map.segment(slot);
    if (!points) std::vector<Eigen::Vector3f>().swap(s.points);
    s.centroid = T * s.centroid;
    for (Eigen::Vector3f& p : s.points) p = (T * p.cast<double>()).cast<float>();
    if (renumber) s.id = out.segments.size();
    if (source) s.source = *source;
    out.descriptors.col(col++) = map.descriptor(slot);
    out.segments.push_back(std::move(s));
  }
}

// A map of `g` with its descriptors in `options`' storage, built at once from all of them.
recognition::SegmentMap build(Gathered g, const StorageOptions& options, bool points) {
  recognition::SegmentMapConfig c;
  c.keep_points = points;
  c.descriptors.descriptor_storage = options.storage == DescriptorStorage::kInt8 ? "int8" : "float";
  if (options.storage == DescriptorStorage::kFaissIvf) {
    if (!recognition::have_faiss())
      throw ConfigError("descriptor storage faiss-ivf: this build of libsegmap has no FAISS (apt-get install "
                        "libfaiss-dev and re-run cmake)");
    // Trained at once on every entry (from_entries: at least exact_below entries).
    c.index.type = "faiss-ivf";
    c.index.exact_below = 1;
    if (options.nlist > 0) c.index.nlist = options.nlist;
  }
  recognition::DescriptorIndex index(g.descriptors, c.descriptors);
  index.fit();  // int8: the quantiser of all the descriptors, whatever their number (no-op otherwise)
  return recognition::SegmentMap::from_entries(std::move(g.segments), std::move(index), c);
}

// MapFile's storage flags as save_map_file will write `file.map`.
void set_storage_flags(MapFile& file) {
  file.faiss_index = file.map.index().approximate();
  file.int8_descriptors = !file.faiss_index && file.map.descriptors().quantised();
}

// number_text for float and double.
template <class T>
std::string shortest(T x) {
  char buf[64];
  const bool plain = x == 0 || (std::fabs(x) >= T(1e-4) && std::fabs(x) < T(1e15));
  const auto r = plain ? std::to_chars(buf, buf + sizeof buf, x, std::chars_format::fixed)
                       : std::to_chars(buf, buf + sizeof buf, x);
  return std::string(buf, r.ptr);
}

std::string point_text(const Eigen::Vector3d& p) {
  return "[" + shortest(p.x()) + "," + shortest(p.y()) + "," + shortest(p.z()) + "]";
}


}  // namespace

std::string number_text(double x) { return shortest(x); }
std::string number_text(float x) { return shortest(x); }

const char* storage_name(DescriptorStorage storage) {
  switch (storage) {
    case DescriptorStorage::kInt8: return "int8";
    case DescriptorStorage::kFaissIvf: return "faiss-ivf";
    case DescriptorStorage::kF32: break;
  }
  return "f32";
}

DescriptorStorage parse_storage(const std::string& name, const std::string& what) {
  for (DescriptorStorage s : {DescriptorStorage::kF32, DescriptorStorage::kInt8, DescriptorStorage::kFaissIvf})
    if (name == storage_name(s)) return s;
  throw ConfigError(what + ": '" + name + "' is not one of f32, int8, faiss-ivf");
}

DescriptorStorage storage_of(const MapFile& file) {
  return file.faiss_index ? DescriptorStorage::kFaissIvf
                          : file.int8_descriptors ? DescriptorStorage::kInt8 : DescriptorStorage::kF32;
}

MapFile load_map_as_stored(const std::filesystem::path& path) {
  recognition::SegmentMapConfig c;
  c.keep_points = true;
  // An int8 store keeps a file's codes whatever their number, and never quantises f32 descriptors
  // below its fit size; `auto` keeps a FAISS index as the map's index when the build has FAISS, and
  // an exact file never reaches exact_below.
  c.descriptors.descriptor_storage = "int8";
  c.descriptors.int8_fit_size = std::numeric_limits<int>::max();
  c.index.type = "auto";
  c.index.exact_below = 1000000000;  // the largest map.index.exact_below allows
  return load_map_file(path, c);
}

Pose Placement::pose() const {
  Pose T = Pose::Identity();
  T.linear() = Eigen::AngleAxisd(yaw_deg * kPi / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = translation;
  return T;
}

std::string format_placement(const Placement& p) {
  return shortest(p.translation.x()) + "," + shortest(p.translation.y()) + "," + shortest(p.translation.z()) + "," +
         shortest(p.yaw_deg);
}

std::vector<double> parse_number_list(const std::string& text, std::size_t count, const std::string& what,
                                      const std::string& expected) {
  std::vector<double> out;
  std::istringstream in(text);
  for (std::string part; std::getline(in, part, ',');) {
    double v = 0;
    const char* end = part.data() + part.size();
    const auto r = std::from_chars(part.data(), end, v);
    if (part.empty() || r.ec != std::errc() || r.ptr != end || !std::isfinite(v))
      throw ConfigError(what + ": '" + part + "' is not a number (expected " + expected + ")");
    out.push_back(v);
  }
  if (out.size() != count || (!text.empty() && text.back() == ','))
    throw ConfigError(what + ": '" + text + "' has " + std::to_string(out.size()) + " numbers (expected " + expected + ")");
  return out;
}

Placement parse_placement(const std::string& text, const std::string& what) {
  const std::vector<double> v = parse_number_list(text, 4, what, "x,y,z,yaw_deg: metres and degrees");
  Placement p;
  p.translation = Eigen::Vector3d(v[0], v[1], v[2]);
  p.yaw_deg = v[3];
  // A map file's scan poses are refused beyond 1e7 m (rigid_transform_problem).
  if (p.translation.norm() > 1e7) throw ConfigError(what + ": a shift beyond 1e7 m");
  return p;
}

std::pair<std::filesystem::path, Placement> parse_placed_path(const std::string& argument) {
  const std::size_t at = argument.rfind('@');
  if (std::filesystem::exists(argument) || at == std::string::npos) return {argument, {}};
  return {argument.substr(0, at), parse_placement(argument.substr(at + 1), argument)};
}

MapFile merge_map_files(const std::vector<MergeInput>& inputs, const MergeOptions& options) {
  if (inputs.empty()) throw InputError("merge: no input maps");
  if (inputs.size() > std::size_t(std::numeric_limits<std::uint16_t>::max()) + 1)
    throw InputError("merge: " + std::to_string(inputs.size()) + " input maps; at most 65536 (the source of a "
                     "segment is 16 bits)");
  const MergeInput& first = inputs.front();
  bool points = !options.drop_points;
  bool any_f32 = false;
  for (const MergeInput& in : inputs) {
    const std::string diff = first.file->descriptor.difference(in.file->descriptor);
    if (!diff.empty())
      throw InputError(in.name + ": cannot be merged with " + first.name + ": " + first.name + " was described by " +
                       first.file->descriptor.describe() + ", " + in.name + " by " + in.file->descriptor.describe() +
                       ": they differ in " + diff);
    points = points && in.file->with_points;
    any_f32 = any_f32 || storage_of(*in.file) == DescriptorStorage::kF32;
  }
  StorageOptions storage;
  if (options.storage) storage = *options.storage;
  else storage.storage = any_f32 ? DescriptorStorage::kF32 : storage_of(*first.file);

  MapFile out;
  out.descriptor = first.file->descriptor;
  out.producer = options.producer;
  out.with_points = points;
  Gathered g;
  g.descriptors.resize(first.file->descriptor.dim, 0);
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    const Pose T = inputs[i].placement.pose();
    gather(inputs[i].file->map, T, points, /*renumber=*/true, static_cast<std::uint16_t>(i), g);
    for (const Pose& p : inputs[i].file->scan_poses) out.scan_poses.push_back(T * p);
  }
  out.map = build(std::move(g), storage, points);
  set_storage_flags(out);
  return out;
}

std::string SubsetFilter::describe() const {
  std::string s;
  const auto add = [&s](const std::string& part) { s += (s.empty() ? "" : ", ") + part; };
  if (box) add("box " + point_text(box->min()) + ".." + point_text(box->max()));
  if (time) add("time [" + shortest(time->first) + "," + shortest(time->second) + "]");
  if (!sources.empty()) {
    std::string list;
    for (std::uint16_t src : sources) list += (list.empty() ? "" : " or ") + std::to_string(src);
    add("source " + list);
  }
  return s.empty() ? "no filter" : s;
}

bool SubsetFilter::accepts(const recognition::MapEntry& e) const {
  if (box && !box->contains(e.centroid)) return false;
  if (time && (e.time < time->first || e.time > time->second)) return false;
  return sources.empty() || std::find(sources.begin(), sources.end(), e.source) != sources.end();
}

MapFile subset_map_file(const MapFile& file, const SubsetFilter& filter, const std::string& name) {
  if (filter.box && filter.box->isEmpty())
    throw ConfigError("subset: the box " + point_text(filter.box->min()) + ".." + point_text(filter.box->max()) +
                      " is empty (a minimum above its maximum)");
  if (filter.time && filter.time->first > filter.time->second)
    throw ConfigError("subset: the time interval [" + shortest(filter.time->first) + "," +
                      shortest(filter.time->second) + "] is empty (its start after its end)");
  const recognition::SegmentMap& map = file.map;
  std::vector<std::uint32_t> keep;
  std::vector<recognition::MapSegment> segments;
  for (std::uint32_t slot = 0; slot < map.slots(); ++slot)
    if (map.alive(slot) && filter.accepts(map.entry(slot))) {
      keep.push_back(slot);
      segments.push_back(map.segment(slot));
    }
  if (keep.empty())
    throw InputError(name + ": no segment passes " + filter.describe() + " (of " + std::to_string(map.size()) +
                     " segments)");
  MapFile out;
  out.descriptor = file.descriptor;
  out.producer = file.producer;
  out.with_points = file.with_points;
  for (const Pose& p : file.scan_poses)
    if (!filter.box || filter.box->contains(p.translation())) out.scan_poses.push_back(p);
  // The kept entries' descriptors as stored: int8 codes with their quantiser, or FAISS codes in their lists.
  out.map = recognition::SegmentMap::from_entries(std::move(segments), map.index().subset(keep), map.config());
  set_storage_flags(out);
  return out;
}

recognition::SegmentMap with_storage(const recognition::SegmentMap& map, const StorageOptions& options) {
  Gathered g;
  g.descriptors.resize(map.descriptor_dim(), 0);
  const bool points = map.config().keep_points;
  gather(map, Pose::Identity(), points, /*renumber=*/false, std::nullopt, g);
  return build(std::move(g), options, points);
}

void convert_storage(MapFile& file, const StorageOptions& options) {
  file.map = with_storage(file.map, options);
  set_storage_flags(file);
}

MapFileSummary summarize_map_file(const MapFile& file) {
  MapFileSummary s;
  const recognition::SegmentMap& map = file.map;
  s.segments = map.size();
  s.scan_poses = file.scan_poses.size();
  for (std::uint32_t slot = 0; slot < map.slots(); ++slot) {
    if (!map.alive(slot)) continue;
    const recognition::MapEntry e = map.entry(slot);
    s.stored_points += map.points(slot).size();
    if (!s.centroid_box) s.centroid_box.emplace(e.centroid, e.centroid);
    s.centroid_box->extend(e.centroid);
    if (!s.time_range) s.time_range.emplace(e.time, e.time);
    s.time_range->first = std::min(s.time_range->first, e.time);
    s.time_range->second = std::max(s.time_range->second, e.time);
    ++s.sources[e.source];
    ++s.classes[e.semantic_class];
  }
  s.memory_bytes = map.memory_bytes();
  return s;
}

void write_centroids_ply(const std::filesystem::path& path, const recognition::SegmentMap& map) {
  std::string out =
      "ply\nformat binary_little_endian 1.0\ncomment segmap map segments: centroids, coloured by semantic class\n"
      "element vertex " +
      std::to_string(map.size()) +
      "\nproperty float x\nproperty float y\nproperty float z\n"
      "property uchar red\nproperty uchar green\nproperty uchar blue\n"
      "property short class\nproperty ushort source\nproperty uint segment\nend_header\n";
  for (std::uint32_t slot = 0; slot < map.slots(); ++slot) {
    if (!map.alive(slot)) continue;
    const recognition::MapEntry e = map.entry(slot);
    for (int k = 0; k < 3; ++k) io::append_bytes(out, static_cast<float>(e.centroid[k]));
    for (std::uint8_t c : segment_class_colour(e.semantic_class)) io::append_bytes(out, c);
    io::append_bytes(out, e.semantic_class);
    io::append_bytes(out, e.source);
    io::append_bytes(out, static_cast<std::uint32_t>(e.id));
  }
  io::write_file_atomic(path, out);
}

void write_points_ply(const std::filesystem::path& path, const recognition::SegmentMap& map, const std::string& name) {
  std::vector<io::ExportSegment> segments;
  std::size_t points = 0;
  for (std::uint32_t slot = 0; slot < map.slots(); ++slot)
    if (map.alive(slot) && !map.points(slot).empty()) {
      segments.push_back({static_cast<std::uint32_t>(map.id(slot)), map.points(slot)});
      points += map.points(slot).size();
    }
  if (points == 0)
    throw InputError(name + ": stores no segment points (a map saved with them: segmap-localize --save-map FILE "
                            "--map-points)");
  io::write_segments(path, segments);
}

void write_segments_csv(const std::filesystem::path& path, const recognition::SegmentMap& map) {
  std::string out = "id,x,y,z,frame,time,class,source,num_points";
  for (int d = 0; d < map.descriptor_dim(); ++d) out += ",d" + std::to_string(d);
  out += '\n';
  for (std::uint32_t slot = 0; slot < map.slots(); ++slot) {
    if (!map.alive(slot)) continue;
    const recognition::MapEntry e = map.entry(slot);
    out += std::to_string(e.id);
    // The map holds centroids in float: their float text reads back to the same value.
    for (int k = 0; k < 3; ++k) out += "," + shortest(static_cast<float>(e.centroid[k]));
    out += "," + std::to_string(e.frame) + "," + shortest(e.time) + "," + std::to_string(e.semantic_class) + "," +
           std::to_string(e.source) + "," + std::to_string(e.num_points);
    const Eigen::VectorXf d = map.descriptor(slot);
    for (Eigen::Index k = 0; k < d.size(); ++k) out += "," + shortest(d[k]);
    out += '\n';
  }
  io::write_file_atomic(path, out);
}

std::uint32_t read_map_file_version(const std::filesystem::path& path) {
  std::ifstream f(path, std::ios::binary);
  char head[12] = {};
  if (!f.read(head, sizeof head)) throw InputError(path.string() + ": cannot read the map file's version");
  std::uint32_t version = 0;
  std::memcpy(&version, head + 8, 4);
  return version;
}

}  // namespace segmap::localization
