// HDF5 layout of a SegmentDataset, version 1 (docs/dataset-format.md).

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <cstdio>
#include <memory>
#include <type_traits>

#include <H5Cpp.h>

#include "segmap/common/error.hpp"
#include "segmap/common/pose_math.hpp"
#include "segmap/dataset/segment_dataset.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/io/binary.hpp"

namespace segmap::dataset {

namespace fs = std::filesystem;

namespace {

// The checksum block: HDF5's user block (bytes HDF5 itself skips), holding the size and a hash of
// every byte after it. Checked before HDF5 parses anything, because HDF5 1.10 can hang or crash on a
// corrupt file (found by scripts/fuzz.sh dataset: an endless loop in a string attribute's read).
constexpr std::size_t kUserBlock = 512;
constexpr char kBlockMagic[] = "SEGMAP-DATASET-CHECKSUM\n";
constexpr unsigned char kHdf5Signature[8] = {0x89, 'H', 'D', 'F', '\r', '\n', 0x1a, '\n'};

// FNV-1a style hash (io/binary.hpp's constants), four 64-bit lanes over 32-byte groups (memory speed),
// the tail byte by byte, folded with the length. For corruption, not for adversaries.
class ContentHash {
 public:
  void add(const unsigned char* p, std::size_t n) {  // n is a multiple of 32 except in the last call
    std::size_t i = 0;
    for (; i + 32 <= n; i += 32)
      for (int k = 0; k < 4; ++k) {
        std::uint64_t w;
        std::memcpy(&w, p + i + 8 * k, 8);
        lane_[k] = (lane_[k] ^ w) * kPrime;
      }
    for (; i < n; ++i) lane_[0] = (lane_[0] ^ p[i]) * kPrime;
    bytes_ += n;
  }
  std::uint64_t value() const {
    std::uint64_t h = io::kFnv1a64Basis;
    for (std::uint64_t x : {lane_[0], lane_[1], lane_[2], lane_[3], bytes_}) h = (h ^ x) * kPrime;
    return h;
  }

 private:
  static constexpr std::uint64_t kPrime = io::kFnv1a64Prime;
  std::uint64_t lane_[4] = {io::kFnv1a64Basis, 0x84222325cbf29ce4ull, 0x9ce484222325cbf2ull, 0x2325cbf29ce48422ull};
  std::uint64_t bytes_ = 0;
};

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};
using File = std::unique_ptr<std::FILE, FileCloser>;

// Hash of the bytes after the user block; `bytes` receives their number.
std::uint64_t hash_after_block(std::FILE* f, const std::string& where, std::uint64_t& bytes) {
  if (std::fseek(f, static_cast<long>(kUserBlock), SEEK_SET) != 0)
    throw InputError(where + ": cannot seek: " + std::strerror(errno));
  std::vector<unsigned char> buf(1 << 20);
  ContentHash h;
  bytes = 0;
  for (;;) {
    const std::size_t got = std::fread(buf.data(), 1, buf.size(), f);
    h.add(buf.data(), got);
    bytes += got;
    if (got < buf.size()) break;
  }
  if (std::ferror(f)) throw InputError(where + ": read error: " + std::strerror(errno));
  return h.value();
}

std::string block_text(std::uint64_t bytes, std::uint64_t hash) {
  char text[160];
  std::snprintf(text, sizeof text, "%sversion: 1\nbytes: %llu\nhash: %016llx\n", kBlockMagic,
                static_cast<unsigned long long>(bytes), static_cast<unsigned long long>(hash));
  return text;
}

// Writes the checksum block into a just-written file (whose user block HDF5 left empty).
void seal_block(const fs::path& path) {
  const std::string where = path.string();
  File f(std::fopen(path.c_str(), "r+b"));
  if (!f) throw OutputError(where + ": cannot reopen to write its checksum: " + std::strerror(errno));
  std::uint64_t bytes = 0;
  const std::uint64_t hash = hash_after_block(f.get(), where, bytes);
  std::string block = block_text(bytes, hash);
  block.resize(kUserBlock, '\0');
  std::rewind(f.get());
  if (std::fwrite(block.data(), 1, block.size(), f.get()) != block.size() || std::fflush(f.get()) != 0) {
    const int err = errno;
    const std::string hint = io::write_failure_hint(path);
    throw OutputError(where + ": cannot write its checksum: " + (hint.empty() ? std::strerror(err) : hint));
  }
}

// Refuses a file whose checksum block is missing or does not match, before HDF5 reads it.
void check_block(const fs::path& path) {
  const std::string where = path.string();
  File f(std::fopen(path.c_str(), "rb"));
  if (!f) throw InputError(where + ": cannot open: " + std::strerror(errno));
  char head[kUserBlock] = {};
  const std::size_t got = std::fread(head, 1, kUserBlock, f.get());
  const std::size_t magic = sizeof(kBlockMagic) - 1;
  if (got < magic || std::memcmp(head, kBlockMagic, magic) != 0) {
    if (got >= 8 && std::memcmp(head, kHdf5Signature, 8) == 0)
      throw InputError(where + ": an HDF5 file without segmap's checksum block (written by another program, or by "
                               "segmap before December 2026): re-extract it, or add the block with "
                               "'segmap-dataset seal " + where + "' if you trust the file");
    throw InputError(where + ": not a segmap dataset (no checksum block, no HDF5 signature)");
  }
  unsigned long long bytes = 0, hash = 0;
  if (std::sscanf(head + magic, "version: 1\nbytes: %llu\nhash: %llx", &bytes, &hash) != 2)
    throw InputError(where + ": corrupt dataset: its checksum block cannot be read");
  std::uint64_t actual_bytes = 0;
  const std::uint64_t actual = hash_after_block(f.get(), where, actual_bytes);
  if (actual_bytes != bytes)
    throw InputError(where + ": truncated or extended dataset: " + std::to_string(actual_bytes + kUserBlock) +
                     " bytes, written as " + std::to_string(bytes + kUserBlock));
  if (actual != hash) throw InputError(where + ": corrupt dataset: checksum mismatch (the file changed after it was written)");
}

template <class T>
const H5::PredType& h5_type() {
  if constexpr (std::is_same_v<T, float>) return H5::PredType::NATIVE_FLOAT;
  else if constexpr (std::is_same_v<T, double>) return H5::PredType::NATIVE_DOUBLE;
  else if constexpr (std::is_same_v<T, std::uint8_t>) return H5::PredType::NATIVE_UINT8;
  else if constexpr (std::is_same_v<T, std::uint16_t>) return H5::PredType::NATIVE_UINT16;
  else if constexpr (std::is_same_v<T, std::uint32_t>) return H5::PredType::NATIVE_UINT32;
  else if constexpr (std::is_same_v<T, std::int32_t>) return H5::PredType::NATIVE_INT32;
  else if constexpr (std::is_same_v<T, std::uint64_t>) return H5::PredType::NATIVE_UINT64;
  else static_assert(sizeof(T) == 0, "unsupported HDF5 element type");
}

// rows x cols array, chunked and deflate-compressed (contiguous when empty).
template <class T>
void write_array(H5::Group& g, const char* name, const std::vector<T>& data, hsize_t cols = 1) {
  const hsize_t rows = cols ? data.size() / cols : 0;
  hsize_t dims[2] = {rows, cols};
  const int rank = cols == 1 ? 1 : 2;
  H5::DataSpace space(rank, dims);
  H5::DSetCreatPropList props;
  if (rows > 0) {
    hsize_t chunk[2] = {std::min<hsize_t>(rows, std::max<hsize_t>(1, 65536 / cols)), cols};
    props.setChunk(rank, chunk);
    props.setShuffle();
    props.setDeflate(4);
  }
  H5::DataSet ds = g.createDataSet(name, h5_type<T>(), space, props);
  if (rows > 0) ds.write(data.data(), h5_type<T>());
}

template <class T>
std::vector<T> read_array(const H5::Group& g, const char* name, hsize_t cols, const std::string& where) {
  if (!g.nameExists(name)) throw InputError(where + ": missing dataset '" + name + "'");
  H5::DataSet ds = g.openDataSet(name);
  H5::DataSpace space = ds.getSpace();
  hsize_t dims[2] = {0, 1};
  const int rank = space.getSimpleExtentNdims();
  if (rank < 1 || rank > 2) throw InputError(where + ": dataset '" + name + "' has rank " + std::to_string(rank));
  space.getSimpleExtentDims(dims);
  if ((rank == 1 ? 1 : dims[1]) != cols)
    throw InputError(where + ": dataset '" + name + "' has " + std::to_string(rank == 1 ? 1 : dims[1]) +
                     " columns, expected " + std::to_string(cols));
  std::vector<T> out(dims[0] * cols);
  if (!out.empty()) ds.read(out.data(), h5_type<T>());
  return out;
}

void write_string_attr(H5::H5Object& obj, const char* name, const std::string& value) {
  H5::StrType type(H5::PredType::C_S1, H5T_VARIABLE);
  H5::Attribute a = obj.createAttribute(name, type, H5::DataSpace(H5S_SCALAR));
  const char* p = value.c_str();
  a.write(type, &p);
}

std::string read_string_attr(const H5::H5Object& obj, const char* name, const std::string& where) {
  if (!obj.attrExists(name)) throw InputError(where + ": missing attribute '" + name + "'");
  H5::Attribute a = obj.openAttribute(name);
  std::string s;
  a.read(a.getStrType(), s);
  return s;
}

template <class T>
void write_scalar_attr(H5::H5Object& obj, const char* name, T value) {
  H5::Attribute a = obj.createAttribute(name, h5_type<T>(), H5::DataSpace(H5S_SCALAR));
  a.write(h5_type<T>(), &value);
}

template <class T>
T read_scalar_attr(const H5::H5Object& obj, const char* name, const std::string& where) {
  if (!obj.attrExists(name)) throw InputError(where + ": missing attribute '" + name + "'");
  T v{};
  obj.openAttribute(name).read(h5_type<T>(), &v);
  return v;
}

void push_pose(std::vector<double>& out, const Pose& T) {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) out.push_back(T.matrix()(r, c));
}

Pose pose_at(const std::vector<double>& v, std::size_t i) {
  Pose T = Pose::Identity();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) T.matrix()(r, c) = v[12 * i + 4 * r + c];
  return T;
}

void write_file(const fs::path& path, const SegmentDataset& d) {
  H5::FileCreatPropList fcpl;
  fcpl.setUserblock(kUserBlock);  // the checksum block, written by seal_block
  H5::H5File file(path.string(), H5F_ACC_TRUNC, fcpl);
  write_scalar_attr<std::int32_t>(file, "schema_version", kSchemaVersion);
  write_string_attr(file, "format", "segmap segment dataset");
  write_scalar_attr<std::int32_t>(file, "num_classes", d.num_classes);
  write_string_attr(file, "config_yaml", d.config_yaml);

  H5::Group seqs = file.createGroup("sequences");
  write_scalar_attr<std::uint32_t>(seqs, "count", static_cast<std::uint32_t>(d.sequences.size()));
  for (std::size_t i = 0; i < d.sequences.size(); ++i) {
    H5::Group s = seqs.createGroup(std::to_string(i));
    write_string_attr(s, "name", d.sequences[i].name);
    write_string_attr(s, "source", d.sequences[i].source);
  }

  const std::size_t n = d.observations.size();
  std::vector<std::uint32_t> sequence(n), track(n), scan(n);
  std::vector<double> time(n), robot_pose, T_world_local, centroid;
  std::vector<std::uint64_t> offsets(n + 1, 0);
  std::vector<std::uint16_t> semantic(n), instance(n);
  std::vector<std::uint8_t> segment_class(n), split(n);
  std::vector<std::int32_t> class_id(n);
  robot_pose.reserve(12 * n), T_world_local.reserve(12 * n), centroid.reserve(3 * n);
  std::vector<float> points;
  for (std::size_t i = 0; i < n; ++i) {
    const SegmentObservation& o = d.observations[i];
    if (o.sequence >= d.sequences.size())
      throw OutputError(path.string() + ": observation " + std::to_string(i) + " names sequence " +
                        std::to_string(o.sequence) + " of " + std::to_string(d.sequences.size()));
    sequence[i] = o.sequence, track[i] = o.track, scan[i] = o.scan, time[i] = o.time;
    push_pose(robot_pose, o.robot_pose);
    push_pose(T_world_local, o.T_world_local);
    centroid.insert(centroid.end(), o.centroid.data(), o.centroid.data() + 3);
    semantic[i] = o.semantic, instance[i] = o.instance;
    segment_class[i] = static_cast<std::uint8_t>(o.segment_class);
    class_id[i] = o.class_id;
    split[i] = static_cast<std::uint8_t>(o.split);
    for (const auto& p : o.points) points.insert(points.end(), p.data(), p.data() + 3);
    offsets[i + 1] = offsets[i] + o.points.size();
  }
  H5::Group obs = file.createGroup("observations");
  write_array(obs, "sequence", sequence);
  write_array(obs, "track", track);
  write_array(obs, "scan", scan);
  write_array(obs, "time", time);
  write_array(obs, "robot_pose", robot_pose, 12);
  write_array(obs, "T_world_local", T_world_local, 12);
  write_array(obs, "centroid", centroid, 3);
  write_array(obs, "point_offset", offsets);
  write_array(obs, "semantic", semantic);
  write_array(obs, "instance", instance);
  write_array(obs, "segment_class", segment_class);
  write_array(obs, "class_id", class_id);
  write_array(obs, "split", split);
  write_array(obs, "points", points, 3);

  const std::size_t m = d.correspondences.size();
  std::vector<std::uint32_t> ca(m), cb(m);
  std::vector<double> jac(m), dist(m);
  std::vector<std::uint8_t> csplit(m);
  for (std::size_t i = 0; i < m; ++i) {
    const Correspondence& c = d.correspondences[i];
    if (c.a >= n || c.b >= n)
      throw OutputError(path.string() + ": correspondence " + std::to_string(i) + " names a missing observation");
    ca[i] = c.a, cb[i] = c.b, jac[i] = c.jaccard, dist[i] = c.centroid_distance;
    csplit[i] = static_cast<std::uint8_t>(c.split);
  }
  H5::Group corr = file.createGroup("correspondences");
  write_array(corr, "a", ca);
  write_array(corr, "b", cb);
  write_array(corr, "jaccard", jac);
  write_array(corr, "centroid_distance", dist);
  write_array(corr, "split", csplit);

  const std::size_t k = d.merges.size();
  std::vector<std::uint32_t> ms(k), mscan(k), mfrom(k), minto(k);
  for (std::size_t i = 0; i < k; ++i)
    ms[i] = d.merges[i].sequence, mscan[i] = d.merges[i].scan, mfrom[i] = d.merges[i].from,
    minto[i] = d.merges[i].into;
  H5::Group merges = file.createGroup("merges");
  write_array(merges, "sequence", ms);
  write_array(merges, "scan", mscan);
  write_array(merges, "from", mfrom);
  write_array(merges, "into", minto);
  file.close();
}

template <class T>
void require_length(const std::vector<T>& v, std::size_t n, const char* name, const std::string& where) {
  if (v.size() != n)
    throw InputError(where + ": '" + name + "' has " + std::to_string(v.size()) + " rows, expected " +
                     std::to_string(n));
}

SegmentDataset read_file(const fs::path& path) {
  const std::string where = path.string();
  H5::H5File file(path.string(), H5F_ACC_RDONLY);
  if (!file.attrExists("schema_version"))
    throw InputError(where + ": not a segmap dataset (no 'schema_version' attribute)");
  const auto version = read_scalar_attr<std::int32_t>(file, "schema_version", where);
  if (version != kSchemaVersion)
    throw InputError(where + ": dataset schema version " + std::to_string(version) + ", this build reads version " +
                     std::to_string(kSchemaVersion) + " (re-extract it with this segmap-dataset)");
  SegmentDataset d;
  d.num_classes = read_scalar_attr<std::int32_t>(file, "num_classes", where);
  d.config_yaml = read_string_attr(file, "config_yaml", where);

  H5::Group seqs = file.openGroup("sequences");
  const auto count = read_scalar_attr<std::uint32_t>(seqs, "count", where);
  for (std::uint32_t i = 0; i < count; ++i) {
    H5::Group s = seqs.openGroup(std::to_string(i));
    d.sequences.push_back({read_string_attr(s, "name", where), read_string_attr(s, "source", where)});
  }

  H5::Group obs = file.openGroup("observations");
  const auto sequence = read_array<std::uint32_t>(obs, "sequence", 1, where);
  const std::size_t n = sequence.size();
  const auto track = read_array<std::uint32_t>(obs, "track", 1, where);
  const auto scan = read_array<std::uint32_t>(obs, "scan", 1, where);
  const auto time = read_array<double>(obs, "time", 1, where);
  const auto robot_pose = read_array<double>(obs, "robot_pose", 12, where);
  const auto T_world_local = read_array<double>(obs, "T_world_local", 12, where);
  const auto centroid = read_array<double>(obs, "centroid", 3, where);
  const auto offsets = read_array<std::uint64_t>(obs, "point_offset", 1, where);
  const auto semantic = read_array<std::uint16_t>(obs, "semantic", 1, where);
  const auto instance = read_array<std::uint16_t>(obs, "instance", 1, where);
  const auto segment_class = read_array<std::uint8_t>(obs, "segment_class", 1, where);
  const auto class_id = read_array<std::int32_t>(obs, "class_id", 1, where);
  const auto split = read_array<std::uint8_t>(obs, "split", 1, where);
  const auto points = read_array<float>(obs, "points", 3, where);
  require_length(track, n, "observations/track", where);
  require_length(scan, n, "observations/scan", where);
  require_length(time, n, "observations/time", where);
  require_length(robot_pose, 12 * n, "observations/robot_pose", where);
  require_length(T_world_local, 12 * n, "observations/T_world_local", where);
  require_length(centroid, 3 * n, "observations/centroid", where);
  require_length(offsets, n + 1, "observations/point_offset", where);
  require_length(semantic, n, "observations/semantic", where);
  require_length(instance, n, "observations/instance", where);
  require_length(segment_class, n, "observations/segment_class", where);
  require_length(class_id, n, "observations/class_id", where);
  require_length(split, n, "observations/split", where);
  if (offsets[0] != 0 || offsets[n] * 3 != points.size())
    throw InputError(where + ": observations/point_offset does not match observations/points");

  d.observations.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    SegmentObservation& o = d.observations[i];
    if (sequence[i] >= d.sequences.size())
      throw InputError(where + ": observation " + std::to_string(i) + " names a missing sequence");
    if (offsets[i + 1] < offsets[i]) throw InputError(where + ": observations/point_offset is not sorted");
    if (segment_class[i] > 2 || split[i] > 1 || class_id[i] >= d.num_classes)
      throw InputError(where + ": observation " + std::to_string(i) + " has an out-of-range class or split");
    o.sequence = sequence[i], o.track = track[i], o.scan = scan[i], o.time = time[i];
    o.robot_pose = pose_at(robot_pose, i);
    o.T_world_local = pose_at(T_world_local, i);
    for (const auto& [name, pose] : {std::pair<const char*, const Pose*>{"robot_pose", &o.robot_pose},
                                     {"T_world_local", &o.T_world_local}}) {
      const std::string problem = rigid_transform_problem(pose->matrix().topRows<3>());
      if (!problem.empty())
        throw InputError(where + ": observations/" + name + " of observation " + std::to_string(i) +
                         " is not a rigid transform: " + problem);
    }
    o.centroid = Eigen::Vector3d(centroid[3 * i], centroid[3 * i + 1], centroid[3 * i + 2]);
    if (!o.centroid.allFinite())
      throw InputError(where + ": observations/centroid of observation " + std::to_string(i) + " is not finite");
    o.semantic = semantic[i], o.instance = instance[i];
    o.segment_class = static_cast<SegmentClass>(segment_class[i]);
    o.class_id = class_id[i];
    o.split = static_cast<Split>(split[i]);
    o.points.resize(offsets[i + 1] - offsets[i]);
    for (std::size_t j = 0; j < o.points.size(); ++j) {
      const float* p = &points[3 * (offsets[i] + j)];
      o.points[j] = Eigen::Vector3f(p[0], p[1], p[2]);
    }
  }

  H5::Group corr = file.openGroup("correspondences");
  const auto ca = read_array<std::uint32_t>(corr, "a", 1, where);
  const auto cb = read_array<std::uint32_t>(corr, "b", 1, where);
  const auto jac = read_array<double>(corr, "jaccard", 1, where);
  const auto dist = read_array<double>(corr, "centroid_distance", 1, where);
  const auto csplit = read_array<std::uint8_t>(corr, "split", 1, where);
  require_length(cb, ca.size(), "correspondences/b", where);
  require_length(jac, ca.size(), "correspondences/jaccard", where);
  require_length(dist, ca.size(), "correspondences/centroid_distance", where);
  require_length(csplit, ca.size(), "correspondences/split", where);
  for (std::size_t i = 0; i < ca.size(); ++i) {
    if (ca[i] >= n || cb[i] >= n || csplit[i] > 1)
      throw InputError(where + ": correspondence " + std::to_string(i) + " is out of range");
    d.correspondences.push_back({ca[i], cb[i], jac[i], dist[i], static_cast<Split>(csplit[i])});
  }

  H5::Group merges = file.openGroup("merges");
  const auto ms = read_array<std::uint32_t>(merges, "sequence", 1, where);
  const auto mscan = read_array<std::uint32_t>(merges, "scan", 1, where);
  const auto mfrom = read_array<std::uint32_t>(merges, "from", 1, where);
  const auto minto = read_array<std::uint32_t>(merges, "into", 1, where);
  require_length(mscan, ms.size(), "merges/scan", where);
  require_length(mfrom, ms.size(), "merges/from", where);
  require_length(minto, ms.size(), "merges/into", where);
  for (std::size_t i = 0; i < ms.size(); ++i) d.merges.push_back({ms[i], mscan[i], mfrom[i], minto[i]});
  return d;
}

}  // namespace

void write_hdf5(const fs::path& path, const SegmentDataset& data) {
  H5::Exception::dontPrint();
  std::error_code ec;
  if (path.has_parent_path()) fs::create_directories(path.parent_path(), ec);
  const fs::path tmp = io::temporary_path_for(path);
  try {
    write_file(tmp, data);
    seal_block(tmp);
  } catch (const H5::Exception& e) {
    const int err = errno;
    fs::remove(tmp, ec);
    std::string why = io::write_failure_hint(path);
    if (why.empty() && err != 0) why = std::strerror(err);
    throw OutputError(path.string() + ": cannot write HDF5 (" + e.getDetailMsg() + (why.empty() ? "" : "; " + why) +
                      ")");
  } catch (...) {
    fs::remove(tmp, ec);
    throw;
  }
  io::rename_into_place(tmp, path);
}

SegmentDataset read_hdf5(const fs::path& path) {
  H5::Exception::dontPrint();
  io::require_regular_file(path);
  check_block(path);
  try {
    return read_file(path);
  } catch (const H5::Exception& e) {
    throw InputError(path.string() + ": not a readable segmap HDF5 dataset (corrupt or truncated?): " +
                     e.getDetailMsg());
  }
}

void seal_hdf5(const fs::path& path) {
  H5::Exception::dontPrint();
  if (!fs::exists(path)) throw InputError(path.string() + ": dataset file not found");
  SegmentDataset d;
  try {
    hsize_t block = 0;
    {
      H5::H5File file(path.string(), H5F_ACC_RDONLY);
      block = file.getCreatePlist().getUserblock();
    }
    if (block == kUserBlock) {  // written with room for the block: write (or rewrite) it in place
      seal_block(path);
      return;
    }
    d = read_file(path);
  } catch (const H5::Exception& e) {
    throw InputError(path.string() + ": not a readable segmap HDF5 dataset (corrupt or truncated?): " +
                     e.getDetailMsg());
  }
  write_hdf5(path, d);
}

}  // namespace segmap::dataset
