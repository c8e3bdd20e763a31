// ApproximateIndex (approximate_index.hpp): the exact index below the threshold, FAISS above it.
// FAISS itself is reached only through faiss_ivf.hpp (compiled when SEGMAP_HAVE_FAISS).

#include "segmap/io/binary.hpp"
#include "segmap/recognition/approximate_index.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <numeric>
#include <random>

#include "faiss_ivf.hpp"
#include "segmap/common/error.hpp"

namespace segmap::recognition {

bool have_faiss() {
#ifdef SEGMAP_HAVE_FAISS
  return true;
#else
  return false;
#endif
}

namespace {

void check_config(const ApproximateIndexConfig& c) {
  if (c.type != "exact" && c.type != "auto" && c.type != "faiss-ivf")
    throw ConfigError("map.index.type: '" + c.type + "' is not one of exact, auto, faiss-ivf");
  if (c.type == "faiss-ivf" && !have_faiss())
    throw ConfigError("map.index.type: faiss-ivf asked for, but this build of libsegmap has no FAISS "
                      "(apt-get install libfaiss-dev and re-run cmake), use exact or auto");
  if (c.codes != "sq8" && c.codes != "pq")
    throw ConfigError("map.index.codes: '" + c.codes + "' is not one of sq8, pq");
  if (c.pq_bytes < 1) throw ConfigError("map.index.pq_bytes: must be at least 1");
  // FAISS trains each 8-bit sub-quantiser's 256 centres on the training sample: fewer points fail there,
  // at the insert that reaches exact_below, hours into a run.
  if (c.codes == "pq" && std::min(c.exact_below, c.training_size) < 256)
    throw ConfigError("map.index.codes: pq needs at least 256 training entries (min(exact_below, training_size) = " +
                      std::to_string(std::min(c.exact_below, c.training_size)) + ")");
  if (c.exact_below < 1) throw ConfigError("map.index.exact_below: must be at least 1");
  if (c.nlist < 1) throw ConfigError("map.index.nlist: must be at least 1");
  if (c.nprobe < 1) throw ConfigError("map.index.nprobe: must be at least 1");
  if (c.training_size < 1) throw ConfigError("map.index.training_size: must be at least 1");
  if (c.seed < 0) throw ConfigError("map.index.seed: must be at least 0");
}

constexpr char kMagic[8] = {'S', 'G', 'M', 'P', 'A', 'N', 'N', 'I'};
// Version 2: FAISS blobs hold every id 0 .. n - 1 (removal masks only) and a direct map; version 1
// blobs had removed entries deleted from their lists and are not read.
constexpr std::uint32_t kVersion = 2;

struct Writer {
  std::vector<std::uint8_t> out;
  template <class T>
  void put(const T& v) {
    const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
    out.insert(out.end(), p, p + sizeof(T));
  }
  void bytes(const void* p, std::size_t n) {
    const auto* b = static_cast<const std::uint8_t*>(p);
    out.insert(out.end(), b, b + n);
  }
};

struct Reader {
  const std::vector<std::uint8_t>& in;
  std::size_t pos, end;
  const std::string& path;
  void need(std::size_t n) const {
    if (n > end - pos)
      throw InputError(path + ": approximate index file truncated at byte " + std::to_string(pos));
  }
  template <class T>
  T get() {
    need(sizeof(T));
    T v;
    std::memcpy(&v, in.data() + pos, sizeof(T));
    pos += sizeof(T);
    return v;
  }
  void bytes(void* p, std::size_t n) {
    need(n);
    std::memcpy(p, in.data() + pos, n);
    pos += n;
  }
};

}  // namespace

ApproximateIndex::ApproximateIndex(int dim, const ApproximateIndexConfig& config, const DescriptorIndexConfig& exact)
    : dim_(dim), config_(config), exact_config_(exact), exact_(dim, exact) {
  check_config(config_);
  use_faiss_ = config_.type == "faiss-ivf" || (config_.type == "auto" && have_faiss());
  // Checked now, not when the map reaches exact_below entries hours into a run.
  if (use_faiss_ && config_.codes == "pq" && dim_ > 0 && dim_ % config_.pq_bytes != 0)
    throw ConfigError("map.index.pq_bytes = " + std::to_string(config_.pq_bytes) + " does not divide the " +
                      std::to_string(dim_) + " descriptor values (FAISS PQ needs equal sub-vectors)");
}

ApproximateIndex ApproximateIndex::from_exact(DescriptorIndex exact, const ApproximateIndexConfig& config) {
  ApproximateIndex idx(exact.dim(), config, exact.config());
  idx.removed_.assign(exact.size(), 0);
  idx.exact_ = std::move(exact);
  if (idx.use_faiss_ && idx.live() >= std::size_t(config.exact_below)) idx.start_faiss();
  return idx;
}

ApproximateIndex ApproximateIndex::from_faiss_blob(const std::vector<std::uint8_t>& blob, int dim, std::size_t entries,
                                                   const ApproximateIndexConfig& config,
                                                   const DescriptorIndexConfig& exact, const std::string& path) {
  ApproximateIndex idx = [&] {
    try {
      return ApproximateIndex(dim, config, exact);
    } catch (const ConfigError& err) {
      throw ConfigError(path + ": " + err.what());
    }
  }();
#ifdef SEGMAP_HAVE_FAISS
  idx.faiss_ = load_faiss_ivf(blob, dim, config, path);
  if (idx.faiss_->size() != entries)
    throw InputError(path + ": the FAISS index holds " + std::to_string(idx.faiss_->size()) + " entries for " +
                     std::to_string(entries) + " segments");
  idx.removed_.assign(entries, 0);
  return idx;
#else
  (void)blob;
  (void)entries;
  throw ConfigError(path + ": holds a FAISS index, but this build of libsegmap has no FAISS (apt-get install "
                    "libfaiss-dev and re-run cmake, or re-save the map from a FAISS build with map.index.type=exact)");
#endif
}

ApproximateIndex::~ApproximateIndex() = default;
ApproximateIndex::ApproximateIndex(ApproximateIndex&&) noexcept = default;
ApproximateIndex& ApproximateIndex::operator=(ApproximateIndex&&) noexcept = default;
ApproximateIndex::ApproximateIndex(const ApproximateIndex& o)
    : dim_(o.dim_),
      config_(o.config_),
      exact_config_(o.exact_config_),
      use_faiss_(o.use_faiss_),
      exact_(o.exact_),
      faiss_(o.faiss_ ? o.faiss_->clone() : nullptr),
      removed_(o.removed_),
      removed_count_(o.removed_count_) {}
ApproximateIndex& ApproximateIndex::operator=(const ApproximateIndex& o) {
  if (this != &o) *this = ApproximateIndex(o);
  return *this;
}

bool ApproximateIndex::approximate() const { return faiss_ != nullptr; }

std::size_t ApproximateIndex::memory_bytes() const {
  std::size_t bytes = removed_.size();
  if (faiss_) return bytes + faiss_->memory_bytes();
  return bytes + exact_.size() * (exact_.bytes_per_descriptor() + sizeof(float));
}

std::string ApproximateIndex::faiss_codes() const { return faiss_ ? faiss_->codes() : std::string(); }

std::size_t ApproximateIndex::bytes_per_descriptor() const {
  return faiss_ ? faiss_->code_bytes() : exact_.bytes_per_descriptor();
}

void ApproximateIndex::start_faiss() {
#ifdef SEGMAP_HAVE_FAISS
  const std::size_t n = exact_.size();
  std::vector<std::uint32_t> live;
  for (std::size_t i = 0; i < n; ++i)
    if (!removed_[i]) live.push_back(std::uint32_t(i));
  if (live.empty()) return;  // nothing to train on: stay exact, try again at the next add
  DescriptorMatrix all(dim_, Eigen::Index(n));
  for (std::size_t i = 0; i < n; ++i) all.col(Eigen::Index(i)) = exact_.descriptor(std::uint32_t(i));
  // The training sample: a seeded partial Fisher-Yates shuffle of the live entries.
  std::vector<std::uint32_t> sample = live;
  std::mt19937_64 rng(std::uint64_t(config_.seed));
  const std::size_t m = std::min<std::size_t>(sample.size(), std::size_t(config_.training_size));
  for (std::size_t i = 0; i < m; ++i) {
    std::uniform_int_distribution<std::size_t> pick(i, sample.size() - 1);
    std::swap(sample[i], sample[pick(rng)]);
  }
  DescriptorMatrix train(dim_, Eigen::Index(m));
  for (std::size_t i = 0; i < m; ++i) train.col(Eigen::Index(i)) = all.col(sample[i]);
  faiss_ = make_faiss_ivf(dim_, train.data(), m, config_);
  // Every entry, removed ones too: ids stay the insertion numbers (the direct map wants them
  // sequential); removed entries are masked in every search until subset() drops them.
  faiss_->add(all.data(), n);
  exact_ = DescriptorIndex(dim_, exact_config_);  // the FAISS index is now the only store
#endif
}

std::uint32_t ApproximateIndex::add(const Eigen::Ref<const Eigen::VectorXf>& descriptor) {
  if (descriptor.size() != dim_)
    throw InputError("ApproximateIndex::add: descriptor of " + std::to_string(descriptor.size()) + " values, index of " +
                     std::to_string(dim_));
  if (!descriptor.allFinite()) throw InputError("ApproximateIndex::add: non-finite descriptor value");
  const auto id = std::uint32_t(removed_.size());
  if (faiss_) {
    Eigen::VectorXf v = descriptor;
    faiss_->add(v.data(), 1);
    removed_.push_back(0);
    return id;
  }
  exact_.add(descriptor);
  removed_.push_back(0);
  if (use_faiss_ && live() >= std::size_t(config_.exact_below)) start_faiss();
  return id;
}

void ApproximateIndex::add_all(const DescriptorMatrix& descriptors) {
  if (descriptors.rows() != dim_ && descriptors.cols() > 0)
    throw InputError("ApproximateIndex::add: descriptors of " + std::to_string(descriptors.rows()) +
                     " values, index of " + std::to_string(dim_));
  Eigen::Index c = 0;
  for (; c < descriptors.cols() && !faiss_; ++c) add(descriptors.col(c));
  if (c < descriptors.cols()) {
    if (!descriptors.rightCols(descriptors.cols() - c).allFinite())
      throw InputError("ApproximateIndex::add: non-finite descriptor value");
    const std::size_t rest = std::size_t(descriptors.cols() - c);
    faiss_->add(descriptors.col(c).data(), rest);
    removed_.resize(removed_.size() + rest, 0);
  }
}

void ApproximateIndex::set_nprobe(int nprobe) {
  if (nprobe < 1) throw ConfigError("map.index.nprobe: must be at least 1");
  config_.nprobe = nprobe;
  if (faiss_) faiss_->set_nprobe(nprobe);
}

void ApproximateIndex::remove(std::uint32_t id) {
  if (id >= removed_.size())
    throw InputError("ApproximateIndex::remove: id " + std::to_string(id) + " of an index of " +
                     std::to_string(removed_.size()));
  if (removed_[id]) return;
  removed_[id] = 1;
  ++removed_count_;
}

Eigen::VectorXf ApproximateIndex::descriptor(std::uint32_t id) const {
  if (id >= removed_.size())
    throw InputError("ApproximateIndex::descriptor: id " + std::to_string(id) + " of an index of " +
                     std::to_string(removed_.size()));
  if (!faiss_) return exact_.descriptor(id);
  Eigen::VectorXf out(dim_);
  faiss_->reconstruct(std::int64_t(id), out.data());
  return out;
}

ApproximateIndex ApproximateIndex::subset(const std::vector<std::uint32_t>& keep) const {
  std::vector<std::int64_t> new_id(removed_.size(), -1);
  for (std::size_t j = 0; j < keep.size(); ++j) {
    if (keep[j] >= removed_.size())
      throw InputError("ApproximateIndex::subset: id " + std::to_string(keep[j]) + " of an index of " +
                       std::to_string(removed_.size()));
    if (new_id[keep[j]] >= 0) throw InputError("ApproximateIndex::subset: id " + std::to_string(keep[j]) + " twice");
    new_id[keep[j]] = std::int64_t(j);
  }
  ApproximateIndex out(dim_, config_, exact_config_);
  out.removed_.assign(keep.size(), 0);
  if (faiss_) out.faiss_ = faiss_->subset(new_id, keep.size());
  else out.exact_ = exact_.subset(keep);
  return out;
}

std::vector<std::uint8_t> ApproximateIndex::faiss_blob() const {
  if (!faiss_) throw InputError("ApproximateIndex::faiss_blob: the index is not approximate");
  return faiss_->serialize();
}

std::vector<std::uint8_t> ApproximateIndex::mask(const std::vector<std::uint8_t>& allowed) const {
  if (!allowed.empty() && allowed.size() != removed_.size())
    throw InputError("ApproximateIndex::knn: " + std::to_string(allowed.size()) + " allowed flags for " +
                     std::to_string(removed_.size()) + " entries");
  if (allowed.empty() && removed_count_ == 0) return {};
  std::vector<std::uint8_t> m(removed_.size());
  for (std::size_t i = 0; i < m.size(); ++i) m[i] = !removed_[i] && (allowed.empty() || allowed[i]);
  return m;
}

// One bit an id (FAISS's IDSelectorBitmap): set when the entry may be returned; empty: all may.
std::vector<std::uint8_t> ApproximateIndex::bitmap(const std::vector<std::uint8_t>& allowed) const {
  const std::vector<std::uint8_t> m = mask(allowed);  // one flag an id (checks the size)
  if (m.empty()) return {};
  std::vector<std::uint8_t> bits((m.size() + 7) / 8, 0);
  for (std::size_t i = 0; i < m.size(); ++i)
    if (m[i]) bits[i >> 3] |= std::uint8_t(1u << (i & 7));
  return bits;
}

std::vector<std::vector<Neighbor>> ApproximateIndex::knn(const DescriptorMatrix& queries, std::size_t k,
                                                         const std::vector<std::uint8_t>& allowed) const {
  if (!faiss_) return exact_.knn(queries, k, mask(allowed));
  if (queries.rows() != dim_)
    throw InputError("ApproximateIndex::knn: queries of " + std::to_string(queries.rows()) + " values, index of " +
                     std::to_string(dim_));
  const std::size_t nq = std::size_t(queries.cols());
  std::vector<std::vector<Neighbor>> out(nq);
  if (nq == 0 || k == 0) return out;
  const std::vector<std::uint8_t> bits = bitmap(allowed);
  std::vector<float> dist(nq * k);
  std::vector<std::int64_t> ids(nq * k);
  faiss_->search(queries.data(), nq, k, bits.empty() ? nullptr : bits.data(), bits.size(), dist.data(), ids.data());
  for (std::size_t q = 0; q < nq; ++q) {
    auto& r = out[q];
    for (std::size_t j = 0; j < k; ++j) {
      const std::int64_t id = ids[q * k + j];
      if (id < 0) continue;
      r.push_back({std::uint32_t(id), std::sqrt(std::max(0.f, dist[q * k + j]))});
    }
    std::sort(r.begin(), r.end(), [](const Neighbor& a, const Neighbor& b) {
      return a.distance < b.distance || (a.distance == b.distance && a.index < b.index);
    });
  }
  return out;
}

void ApproximateIndex::save(const std::string& path) const {
  Writer w;
  w.bytes(kMagic, sizeof kMagic);
  w.put(kVersion);
  w.put(std::int32_t(dim_));
  const std::uint8_t index_code = config_.type == "exact" ? 0 : config_.type == "auto" ? 1 : 2;
  w.put(index_code);
  w.put(std::int32_t(config_.exact_below));
  w.put(std::int32_t(config_.nlist));
  w.put(std::int32_t(config_.nprobe));
  w.put(std::int32_t(config_.training_size));
  w.put(std::int32_t(config_.seed));
  w.put(std::uint8_t(exact_config_.descriptor_storage == "int8"));
  w.put(std::int32_t(exact_config_.int8_fit_size));
  w.put(exact_config_.int8_refit_growth);
  w.put(std::uint8_t(exact_config_.int8_distances == "integer"));
  w.put(std::uint64_t(removed_.size()));
  w.bytes(removed_.data(), removed_.size());
  w.put(std::uint8_t(faiss_ ? 1 : 0));
  if (faiss_) {
    const std::vector<std::uint8_t> blob = faiss_->serialize();
    w.put(std::uint64_t(blob.size()));
    w.bytes(blob.data(), blob.size());
  } else {
    const std::size_t n = exact_.size();
    w.put(std::uint8_t(exact_.quantised()));
    if (exact_.quantised()) {
      w.bytes(exact_.quantiser().scale.data(), std::size_t(dim_) * sizeof(float));
      w.bytes(exact_.quantiser().zero.data(), std::size_t(dim_) * sizeof(float));
      w.put(std::uint64_t(exact_.values_clamped()));
      std::vector<std::int8_t> codes(static_cast<std::size_t>(dim_));
      for (std::size_t i = 0; i < n; ++i) {
        exact_.codes(std::uint32_t(i), codes.data());
        w.bytes(codes.data(), codes.size());
      }
    } else {
      for (std::size_t i = 0; i < n; ++i) {
        const Eigen::VectorXf d = exact_.descriptor(std::uint32_t(i));
        w.bytes(d.data(), std::size_t(dim_) * sizeof(float));
      }
    }
  }
  w.put(io::fnv1a64(w.out.data(), w.out.size()));
  std::ofstream f(path, std::ios::binary);
  if (!f) throw OutputError(path + ": cannot open for writing the approximate index");
  f.write(reinterpret_cast<const char*>(w.out.data()), std::streamsize(w.out.size()));
  if (!f) throw OutputError(path + ": writing the approximate index failed");
}

ApproximateIndex ApproximateIndex::load(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError(path + ": cannot open the approximate index file");
  const std::vector<std::uint8_t> in((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  if (in.size() < sizeof kMagic + sizeof(std::uint64_t) || std::memcmp(in.data(), kMagic, sizeof kMagic) != 0)
    throw InputError(path + ": not an approximate index file (no SGMPANNI header)");
  Reader r{in, sizeof kMagic, in.size() - sizeof(std::uint64_t), path};
  const auto version = r.get<std::uint32_t>();
  if (version != kVersion)
    throw InputError(path + ": approximate index file version " + std::to_string(version) + ", this build reads " +
                     std::to_string(kVersion));
  std::uint64_t stored_sum;
  std::memcpy(&stored_sum, in.data() + r.end, sizeof stored_sum);
  if (io::fnv1a64(in.data(), r.end) != stored_sum)
    throw InputError(path + ": approximate index file corrupt or truncated (checksum mismatch)");
  const int dim = r.get<std::int32_t>();
  if (dim < 1 || dim > 65536) throw InputError(path + ": bad descriptor dimension " + std::to_string(dim));
  ApproximateIndexConfig c;
  const auto index_code = r.get<std::uint8_t>();
  if (index_code > 2) throw InputError(path + ": unknown index type code " + std::to_string(index_code));
  c.type = index_code == 0 ? "exact" : index_code == 1 ? "auto" : "faiss-ivf";
  c.exact_below = r.get<std::int32_t>();
  c.nlist = r.get<std::int32_t>();
  c.nprobe = r.get<std::int32_t>();
  c.training_size = r.get<std::int32_t>();
  c.seed = r.get<std::int32_t>();
  DescriptorIndexConfig e;
  e.descriptor_storage = r.get<std::uint8_t>() ? "int8" : "float";
  e.int8_fit_size = r.get<std::int32_t>();
  e.int8_refit_growth = r.get<double>();
  e.int8_distances = r.get<std::uint8_t>() ? "integer" : "dequantised-gemm";
  const auto n = r.get<std::uint64_t>();
  r.need(n);
  ApproximateIndex idx = [&] {
    try {
      return ApproximateIndex(dim, c, e);
    } catch (const ConfigError& err) {
      throw ConfigError(path + ": " + err.what());
    }
  }();
  idx.removed_.resize(n);
  r.bytes(idx.removed_.data(), n);
  idx.removed_count_ = std::size_t(std::count_if(idx.removed_.begin(), idx.removed_.end(), [](std::uint8_t b) { return b != 0; }));
  const auto has_faiss = r.get<std::uint8_t>();
  if (has_faiss) {
    const auto len = r.get<std::uint64_t>();
    r.need(len);
    std::vector<std::uint8_t> blob(in.begin() + std::ptrdiff_t(r.pos), in.begin() + std::ptrdiff_t(r.pos + len));
    r.pos += len;
#ifdef SEGMAP_HAVE_FAISS
    idx.faiss_ = load_faiss_ivf(blob, dim, c, path);
    if (idx.faiss_->size() != n)
      throw InputError(path + ": the FAISS index holds " + std::to_string(idx.faiss_->size()) + " entries, the file " +
                       std::to_string(n));
#else
    throw ConfigError(path + ": holds a FAISS index, but this build of libsegmap has no FAISS");
#endif
  } else {
    const auto quantised = r.get<std::uint8_t>();
    if (quantised) {
      DescriptorQuantiser q;
      q.scale.resize(dim);
      q.zero.resize(dim);
      r.bytes(q.scale.data(), std::size_t(dim) * sizeof(float));
      r.bytes(q.zero.data(), std::size_t(dim) * sizeof(float));
      const auto clamped = r.get<std::uint64_t>();
      r.need(n * std::size_t(dim));
      std::vector<std::int8_t> codes(n * std::size_t(dim));
      r.bytes(codes.data(), codes.size());
      try {
        idx.exact_ = DescriptorIndex::from_codes(q, codes, e, clamped);
      } catch (const InputError& err) {
        throw InputError(path + ": " + err.what());
      }
    } else {
      r.need(n * std::size_t(dim) * sizeof(float));
      DescriptorMatrix m(dim, Eigen::Index(n));
      r.bytes(m.data(), n * std::size_t(dim) * sizeof(float));
      idx.exact_ = DescriptorIndex(m, e);  // int8 not yet fitted: fewer than int8_fit_size entries
    }
  }
  if (r.pos != r.end) throw InputError(path + ": " + std::to_string(r.end - r.pos) + " unexpected bytes at the end");
  return idx;
}

}  // namespace segmap::recognition
