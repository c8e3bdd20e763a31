#include "segmap/localization/map_file.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "segmap/common/error.hpp"
#include "segmap/common/pose_math.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/io/binary.hpp"

namespace segmap::localization {

namespace {
constexpr char kMagic[8] = {'S', 'E', 'G', 'M', 'A', 'P', 'M', 'F'};
// Per record before the descriptor: id u64, centroid 3 f64, frame u64, time f64, class i16,
// source u16, num_points u32, stored points u32.
constexpr std::size_t kRecordHeader = 8 + 24 + 8 + 8 + 2 + 2 + 4 + 4;
// The header's descriptor storage byte (version 2; reserved and 0 in version 1). Version 3 adds
// kStorageFaiss: the records hold no descriptor, the index part holds them as a FAISS IVF-SQ8 index.
constexpr std::uint8_t kStorageFloat = 0, kStorageInt8 = 1, kStorageFaiss = 2;
// Version 3's index part, after the records: u8 kind, u64 bytes, the bytes.
constexpr std::uint8_t kIndexNone = 0, kIndexFaissIvfSq8 = 1;

}  // namespace

void save_map_file(const std::filesystem::path& path, const recognition::SegmentMap& map,
                   const description::DescriptorSignature& d, const PoseList& scan_poses, bool with_points,
                   const std::string& producer) {
  if (d.dim != map.descriptor_dim())
    throw OutputError(path.string() + ": the map's descriptors have " + std::to_string(map.descriptor_dim()) +
                      " values, its signature says " + std::to_string(d.dim));
  // The descriptors as the map holds them: a FAISS index (its codes, lists and direct map) once the
  // map's index is approximate, int8 codes and their quantiser once the map is quantised, else f32
  // (an int8 map below its fit size too), so that a loaded map is the saved map.
  const recognition::DescriptorIndex& index = map.descriptors();
  const bool faiss = map.index().approximate();
  const bool int8 = !faiss && index.quantised();
  std::vector<std::uint8_t> faiss_blob;
  if (faiss) {
    // The live slots in slot order are the records' order: a FAISS index of them renumbered 0, 1, ...
    std::vector<std::uint32_t> live;
    for (std::uint32_t i = 0; i < map.slots(); ++i)
      if (map.alive(i)) live.push_back(i);
    faiss_blob = map.index().removed() == 0 ? map.index().faiss_blob() : map.index().subset(live).faiss_blob();
  }
  std::string header;
  io::append_bytes(header, static_cast<std::uint32_t>(d.dim));
  io::append_bytes(header, static_cast<std::uint64_t>(map.size()));
  io::append_bytes(header, static_cast<std::uint64_t>(scan_poses.size()));
  io::append_bytes(header, static_cast<std::uint8_t>(with_points ? 1 : 0));
  io::append_bytes(header, static_cast<std::uint8_t>(d.has_preprocessing ? 1 : 0));
  io::append_bytes(header, static_cast<std::uint8_t>(d.preprocessing.align ? 1 : 0));
  io::append_bytes(header, static_cast<std::uint8_t>(faiss ? kStorageFaiss : int8 ? kStorageInt8 : kStorageFloat));
  io::append_bytes(header, static_cast<std::int32_t>(d.preprocessing.grid_x));
  io::append_bytes(header, static_cast<std::int32_t>(d.preprocessing.grid_y));
  io::append_bytes(header, static_cast<std::int32_t>(d.preprocessing.grid_z));
  io::append_bytes(header, d.preprocessing.min_voxel_m);
  io::append_bytes(header, d.model_hash);
  io::append_string(header, d.kind);
  io::append_string(header, d.parameters);
  io::append_string(header, producer);

  std::string s(kMagic, sizeof(kMagic));
  io::append_bytes(s, kMapFileVersion);
  io::append_bytes(s, static_cast<std::uint32_t>(header.size()));
  s += header;
  if (int8) {
    const recognition::DescriptorQuantiser& q = index.quantiser();
    s.append(reinterpret_cast<const char*>(q.scale.data()), sizeof(float) * std::size_t(d.dim));
    s.append(reinterpret_cast<const char*>(q.zero.data()), sizeof(float) * std::size_t(d.dim));
    io::append_bytes(s, static_cast<std::uint64_t>(index.values_clamped()));
  }
  for (const Pose& p : scan_poses)
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) io::append_bytes(s, p.matrix()(r, c));
  std::vector<std::int8_t> codes(static_cast<std::size_t>(d.dim));
  for (std::uint32_t i = 0; i < map.slots(); ++i) {
    if (!map.alive(i)) continue;
    const recognition::MapEntry e = map.entry(i);
    const std::vector<Eigen::Vector3f>& e_points = map.points(i);
    io::append_bytes(s, e.id);
    for (int k = 0; k < 3; ++k) io::append_bytes(s, e.centroid[k]);
    io::append_bytes(s, e.frame);
    io::append_bytes(s, e.time);
    io::append_bytes(s, e.semantic_class);
    io::append_bytes(s, e.source);
    io::append_bytes(s, e.num_points);
    const std::uint32_t stored = with_points ? static_cast<std::uint32_t>(e_points.size()) : 0;
    io::append_bytes(s, stored);
    if (faiss) {
      // in the index part
    } else if (int8) {
      index.codes(i, codes.data());
      s.append(reinterpret_cast<const char*>(codes.data()), codes.size());
    } else {
      const Eigen::VectorXf desc = map.descriptor(i);
      s.append(reinterpret_cast<const char*>(desc.data()), sizeof(float) * static_cast<std::size_t>(desc.size()));
    }
    for (std::uint32_t k = 0; k < stored; ++k) s.append(reinterpret_cast<const char*>(e_points[k].data()), 12);
  }
  io::append_bytes(s, faiss ? kIndexFaissIvfSq8 : kIndexNone);
  io::append_bytes(s, static_cast<std::uint64_t>(faiss_blob.size()));
  s.append(reinterpret_cast<const char*>(faiss_blob.data()), faiss_blob.size());
  io::append_bytes(s, io::fnv1a64(s.data(), s.size()));
  io::write_file_atomic(path, s);
}

MapFile load_map_file(const std::filesystem::path& path, const recognition::SegmentMapConfig& config) {
  const std::string s = io::read_file(path);
  const std::string where = path.string() + ": ";
  if (s.size() < 8 || std::memcmp(s.data(), kMagic, 8) != 0)
    throw InputError(where + "not a segmap map file (no SEGMAPMF magic)");
  io::ByteReader r(s, path.string(), "map file");
  r.seek(8);
  const auto version = r.get<std::uint32_t>("the version");
  if (version < 1 || version > kMapFileVersion)
    throw InputError(where + "map file version " + std::to_string(version) + "; this build reads versions 1 to " +
                     std::to_string(kMapFileVersion));
  const auto header_bytes = r.get<std::uint32_t>("the header size");
  r.need(header_bytes, "the header");
  const std::size_t body = r.offset() + header_bytes;
  MapFile out;
  description::DescriptorSignature& d = out.descriptor;
  d.dim = static_cast<int>(r.get<std::uint32_t>("the header"));
  const auto segments = r.get<std::uint64_t>("the header");
  const auto poses = r.get<std::uint64_t>("the header");
  out.with_points = r.get<std::uint8_t>("the header") != 0;
  d.has_preprocessing = r.get<std::uint8_t>("the header") != 0;
  d.preprocessing.align = r.get<std::uint8_t>("the header") != 0;
  const auto storage = r.get<std::uint8_t>("the header");  // version 1: reserved, 0
  d.preprocessing.grid_x = r.get<std::int32_t>("the header");
  d.preprocessing.grid_y = r.get<std::int32_t>("the header");
  d.preprocessing.grid_z = r.get<std::int32_t>("the header");
  d.preprocessing.min_voxel_m = r.get<double>("the header");
  d.model_hash = r.get<std::uint64_t>("the header");
  d.kind = r.get_string("the descriptor kind");
  d.parameters = r.get_string("the descriptor parameters");
  out.producer = r.get_string("the producer");
  if (r.offset() > body) throw r.corrupt("header longer than its stated size");
  r.seek(body);
  if (d.dim <= 0 || d.dim > 100000)
    throw r.corrupt("descriptor size " + std::to_string(d.dim));
  const std::uint8_t max_storage = version >= 3 ? kStorageFaiss : version == 2 ? kStorageInt8 : kStorageFloat;
  if (storage > max_storage)
    throw r.corrupt("descriptor storage " + std::to_string(storage) + " in a version " +
                     std::to_string(version) + " file (0: float" + (version >= 2 ? ", 1: int8" : "") +
                     (version >= 3 ? ", 2: FAISS index)" : ")"));
  const bool int8 = storage == kStorageInt8, faiss = storage == kStorageFaiss;
  out.int8_descriptors = int8;
  out.faiss_index = faiss;
  recognition::DescriptorQuantiser quantiser;
  std::uint64_t clamped = 0;
  if (int8) {
    const std::string what = "the descriptor quantiser (" + std::to_string(d.dim) + " scales and zero points)";
    quantiser.scale.resize(d.dim);
    quantiser.zero.resize(d.dim);
    r.copy(quantiser.scale.data(), sizeof(float) * std::size_t(d.dim), what);
    r.copy(quantiser.zero.data(), sizeof(float) * std::size_t(d.dim), what);
    clamped = r.get<std::uint64_t>(what);
    const std::string problem = quantiser.problem();
    if (!problem.empty()) throw r.corrupt("descriptor quantiser: " + problem);
  }
  const std::size_t value_bytes = faiss ? 0 : int8 ? 1 : 4;
  const std::size_t min_record = kRecordHeader + std::size_t(d.dim) * value_bytes;
  if (poses > r.left() / 96 || segments > r.left() / min_record)
    throw InputError(where + "truncated map file: " + std::to_string(s.size()) + " bytes cannot hold the " +
                     std::to_string(poses) + " poses and " + std::to_string(segments) + " segments of its header");
  for (std::uint64_t i = 0; i < poses; ++i) {
    Eigen::Matrix<double, 3, 4> m;
    for (int row = 0; row < 3; ++row)
      for (int c = 0; c < 4; ++c) m(row, c) = r.get<double>("the scan poses");
    const std::string problem = rigid_transform_problem(m);
    if (!problem.empty())
      throw r.corrupt("scan pose " + std::to_string(i) + " is not a rigid transform: " + problem);
    Pose p = Pose::Identity();
    p.matrix().topRows<3>() = m;
    out.scan_poses.push_back(p);
  }
  std::vector<recognition::MapSegment> entries;
  entries.reserve(static_cast<std::size_t>(segments));
  DescriptorMatrix floats;
  std::vector<std::int8_t> codes;
  if (int8) codes.resize(static_cast<std::size_t>(segments) * std::size_t(d.dim));
  else if (!faiss) floats.resize(d.dim, static_cast<Eigen::Index>(segments));
  for (std::uint64_t i = 0; i < segments; ++i) {
    const std::string what = "segment " + std::to_string(i) + " of " + std::to_string(segments);
    recognition::MapSegment e;
    e.id = r.get<std::uint64_t>(what);
    for (int k = 0; k < 3; ++k) e.centroid[k] = r.get<double>(what);
    e.frame = r.get<std::uint64_t>(what);
    e.time = r.get<double>(what);
    e.semantic_class = r.get<std::int16_t>(what);
    e.source = r.get<std::uint16_t>(what);
    e.num_points = r.get<std::uint32_t>(what);
    const auto stored = r.get<std::uint32_t>(what);
    if (int8) r.copy(codes.data() + i * std::size_t(d.dim), std::size_t(d.dim), what);
    else if (!faiss) r.copy(floats.col(static_cast<Eigen::Index>(i)).data(), std::size_t(d.dim) * 4, what);
    if (!e.centroid.allFinite() || !std::isfinite(e.time) ||
        (!int8 && !faiss && !floats.col(static_cast<Eigen::Index>(i)).allFinite()))
      throw r.corrupt(what + " has a non-finite centroid, time or descriptor");
    r.need(std::size_t(stored) * 12, what);
    if (config.keep_points) {
      e.points.resize(stored);
      for (std::uint32_t k = 0; k < stored; ++k) r.copy(e.points[k].data(), 12, what);
    } else {
      r.skip(std::size_t(stored) * 12, what);
    }
    entries.push_back(std::move(e));
  }
  std::vector<std::uint8_t> faiss_blob;
  if (version >= 3) {
    const auto kind = r.get<std::uint8_t>("the index part");
    const auto bytes = r.get<std::uint64_t>("the index part");
    if (kind != (faiss ? kIndexFaissIvfSq8 : kIndexNone) || (!faiss && bytes != 0))
      throw r.corrupt("index part of kind " + std::to_string(kind) + " and " +
                       std::to_string(bytes) + " bytes with descriptor storage " + std::to_string(storage) +
                       " (expected kind " + std::to_string(faiss ? kIndexFaissIvfSq8 : kIndexNone) + ")");
    const std::string what = "the FAISS index (" + std::to_string(bytes) + " bytes)";
    r.need(static_cast<std::size_t>(std::min<std::uint64_t>(bytes, std::uint64_t(s.size()) + 1)), what);
    faiss_blob.resize(static_cast<std::size_t>(bytes));
    r.copy(faiss_blob.data(), faiss_blob.size(), what);
  }
  if (r.left() < 8) throw InputError(where + "truncated map file: " + std::to_string(s.size()) + " bytes, no checksum");
  if (r.left() > 8)
    throw r.corrupt(std::to_string(r.left() - 8) + " bytes after the " +
                     (version >= 3 ? "index part" : "last segment"));
  const auto stored_sum = r.get<std::uint64_t>("the checksum");
  if (stored_sum != io::fnv1a64(s.data(), s.size() - 8))
    throw r.corrupt("checksum mismatch (the file was changed after it was written)");
  if (faiss) {
    // The file's FAISS index (checksummed above, so FAISS parses what save_map_file wrote): kept as
    // the map's index unless the config asks for an exact map, which gets the decoded descriptors in
    // its storage (as a float map gets an int8 file's codes decoded). Without FAISS: a ConfigError
    // naming the file.
    const bool keep = config.index.type == "faiss-ivf" || (config.index.type == "auto" && recognition::have_faiss());
    recognition::ApproximateIndexConfig ic = config.index;
    if (!keep) ic.type = "exact";  // only to decode (and without FAISS, for from_faiss_blob's own error)
    recognition::ApproximateIndex ann = recognition::ApproximateIndex::from_faiss_blob(
        faiss_blob, d.dim, static_cast<std::size_t>(segments), ic, config.descriptors, path.string());
    if (keep) {
      out.map = recognition::SegmentMap::from_entries(std::move(entries), std::move(ann), config);
      return out;
    }
    DescriptorMatrix decoded(d.dim, static_cast<Eigen::Index>(segments));
    for (std::uint32_t i = 0; i < ann.size(); ++i) decoded.col(i) = ann.descriptor(i);
    out.map = recognition::SegmentMap::from_entries(std::move(entries), recognition::DescriptorIndex(decoded, config.descriptors),
                                                    config);
    return out;
  }
  // The map's storage is the config's: int8 codes are used as stored, or decoded for a float map;
  // float descriptors are quantised by an int8 map as it would quantise them when built.
  const recognition::DescriptorIndexConfig& storage_config = config.descriptors;
  recognition::DescriptorIndex index = [&] {
    if (!int8) return recognition::DescriptorIndex(floats, storage_config);
    recognition::DescriptorIndex q = recognition::DescriptorIndex::from_codes(quantiser, codes, storage_config, clamped);
    if (storage_config.descriptor_storage == "int8") return q;
    DescriptorMatrix decoded(d.dim, static_cast<Eigen::Index>(segments));
    for (std::uint32_t i = 0; i < q.size(); ++i) decoded.col(i) = q.descriptor(i);
    return recognition::DescriptorIndex(decoded, storage_config);
  }();
  // The saved segments are already unique: no duplicate rule while loading, the config's after.
  out.map = recognition::SegmentMap::from_entries(std::move(entries), std::move(index), config);
  return out;
}

void check_map_descriptor(const std::filesystem::path& path, const description::DescriptorSignature& map,
                          const description::DescriptorSignature& model) {
  const std::string diff = map.difference(model);
  if (diff.empty()) return;
  throw InputError(path.string() + ": the map was described by " + map.describe() + "; this run describes with " +
                   model.describe() + ": they differ in " + diff + ". Localize with the descriptor (and model) that built the map");
}

}  // namespace segmap::localization
