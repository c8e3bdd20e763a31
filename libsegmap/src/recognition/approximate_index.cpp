// ApproximateIndex (approximate_index.hpp): the exact index below the threshold, FAISS above it.
// FAISS itself is reached only through faiss_ivf.hpp (compiled when SEGMAP_HAVE_FAISS).

#include "segmap/recognition/approximate_index.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

#include "faiss_ivf.hpp"
#include "segmap/common/error.hpp"
#include "segmap/config/fields.hpp"

namespace segmap::recognition {

bool have_faiss() {
#ifdef SEGMAP_HAVE_FAISS
  return true;
#else
  return false;
#endif
}

namespace {

// The ranges and choices of the config's visit list, then what they cannot say.
void check_config(const ApproximateIndexConfig& c) {
  config::validate(c, "map.index.");
  if (c.type == "faiss-ivf" && !have_faiss())
    throw ConfigError("map.index.type: faiss-ivf asked for, but this build of libsegmap has no FAISS "
                      "(apt-get install libfaiss-dev and re-run cmake), use exact or auto");
  // FAISS trains each 8-bit sub-quantiser's 256 centres on the training sample: fewer points fail there,
  // at the insert that reaches exact_below, hours into a run.
  if (c.codes == "pq" && std::min(c.exact_below, c.training_size) < 256)
    throw ConfigError("map.index.codes: pq needs at least 256 training entries (min(exact_below, training_size) = " +
                      std::to_string(std::min(c.exact_below, c.training_size)) + ")");
}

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

}  // namespace segmap::recognition
