#include "segmap/recognition/descriptor_index.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "segmap/common/error.hpp"
#include "segmap/recognition/int8_dots.hpp"

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>
#define SEGMAP_INT8_AVX2 1
#endif

namespace segmap::recognition {

namespace int8 {
namespace {
void integer_dots_plain(const std::int8_t* codes, int pairs, std::size_t blocks, const std::int32_t* wpair, int nq,
                        std::int32_t* out) {
  const std::size_t rows = blocks * kLanes;
  for (std::size_t b = 0; b < blocks; ++b) {
    const std::int8_t* blk = codes + b * kLanes * 2 * std::size_t(pairs);
    for (int j = 0; j < nq; ++j) {
      std::int32_t acc[kLanes] = {};
      const std::int32_t* w = wpair + std::size_t(j) * std::size_t(pairs);
      for (int p = 0; p < pairs; ++p) {
        const std::int32_t w0 = static_cast<std::int16_t>(w[p] & 0xffff);
        const std::int32_t w1 = static_cast<std::int16_t>(static_cast<std::uint32_t>(w[p]) >> 16);
        const std::int8_t* c = blk + 16 * p;
        for (int e = 0; e < kLanes; ++e) acc[e] += w0 * c[2 * e] + w1 * c[2 * e + 1];
      }
      std::copy(acc, acc + kLanes, out + std::size_t(j) * rows + b * kLanes);
    }
  }
}

#ifdef SEGMAP_INT8_AVX2
// One body for both instruction sets: MAC(acc, codes, weights) adds the pair products to acc.
#define SEGMAP_PAIR_DOTS_BODY(MAC)                                                                         \
  const std::size_t rows = blocks * kLanes;                                                               \
  const std::size_t P = static_cast<std::size_t>(pairs);                                                  \
  for (std::size_t b = 0; b < blocks; ++b) {                                                              \
    const std::int8_t* blk = codes + b * kLanes * 2 * P;                                                  \
    int j = 0;                                                                                            \
    for (; j + 4 <= nq; j += 4) {                                                                         \
      const std::int32_t* w0 = wpair + std::size_t(j) * P;                                               \
      const std::int32_t* w1 = w0 + P;                                                                    \
      const std::int32_t* w2 = w1 + P;                                                                    \
      const std::int32_t* w3 = w2 + P;                                                                    \
      __m256i a0 = _mm256_setzero_si256(), a1 = a0, a2 = a0, a3 = a0;                                     \
      for (std::size_t p = 0; p < P; ++p) {                                                               \
        const __m256i c = _mm256_cvtepi8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(blk + 16 * p))); \
        a0 = MAC(a0, c, _mm256_set1_epi32(w0[p]));                                                        \
        a1 = MAC(a1, c, _mm256_set1_epi32(w1[p]));                                                        \
        a2 = MAC(a2, c, _mm256_set1_epi32(w2[p]));                                                        \
        a3 = MAC(a3, c, _mm256_set1_epi32(w3[p]));                                                        \
      }                                                                                                   \
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + std::size_t(j) * rows + b * kLanes), a0);     \
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + std::size_t(j + 1) * rows + b * kLanes), a1); \
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + std::size_t(j + 2) * rows + b * kLanes), a2); \
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + std::size_t(j + 3) * rows + b * kLanes), a3); \
    }                                                                                                     \
    for (; j < nq; ++j) {                                                                                 \
      const std::int32_t* w = wpair + std::size_t(j) * P;                                                 \
      __m256i a = _mm256_setzero_si256();                                                                 \
      for (std::size_t p = 0; p < P; ++p) {                                                               \
        const __m256i c = _mm256_cvtepi8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(blk + 16 * p))); \
        a = MAC(a, c, _mm256_set1_epi32(w[p]));                                                           \
      }                                                                                                   \
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + std::size_t(j) * rows + b * kLanes), a);      \
    }                                                                                                     \
  }

#define SEGMAP_MAC_AVX2(acc, c, w) _mm256_add_epi32(acc, _mm256_madd_epi16(c, w))
#define SEGMAP_MAC_VNNI(acc, c, w) _mm256_dpwssd_epi32(acc, c, w)

__attribute__((target("avx2"))) void integer_dots_avx2(const std::int8_t* codes, int pairs, std::size_t blocks,
                                                       const std::int32_t* wpair, int nq, std::int32_t* out) {
  SEGMAP_PAIR_DOTS_BODY(SEGMAP_MAC_AVX2)
}

// vpdpwssd: the multiply-adds and the accumulation in one instruction (no saturation: the same sums).
__attribute__((target("avx2,avx512vnni,avx512vl"))) void integer_dots_vnni(const std::int8_t* codes, int pairs,
                                                                           std::size_t blocks,
                                                                           const std::int32_t* wpair, int nq,
                                                                           std::int32_t* out) {
  SEGMAP_PAIR_DOTS_BODY(SEGMAP_MAC_VNNI)
}
#undef SEGMAP_MAC_VNNI
#undef SEGMAP_MAC_AVX2
#undef SEGMAP_PAIR_DOTS_BODY
#endif
}  // namespace

Kernel best_kernel() {
#ifdef SEGMAP_INT8_AVX2
  static const Kernel best = __builtin_cpu_supports("avx512vnni") && __builtin_cpu_supports("avx512vl") &&
                                     __builtin_cpu_supports("avx2")
                                 ? Kernel::kAvx512Vnni
                                 : __builtin_cpu_supports("avx2") ? Kernel::kAvx2 : Kernel::kPlain;
  return best;
#else
  return Kernel::kPlain;
#endif
}

const char* kernel_name(Kernel k) {
  switch (k) {
    case Kernel::kAvx512Vnni: return "avx512-vnni";
    case Kernel::kAvx2: return "avx2";
    case Kernel::kPlain: break;
  }
  return "plain";
}

// The same integer sums on every path (exact), so the distances do not depend on the CPU.
void pair_dots(const std::int8_t* codes, int pairs, std::size_t blocks, const std::int32_t* wpair, int nq,
               std::int32_t* out, Kernel kernel) {
  if (static_cast<int>(kernel) > static_cast<int>(best_kernel())) kernel = best_kernel();
#ifdef SEGMAP_INT8_AVX2
  if (kernel == Kernel::kAvx512Vnni) return integer_dots_vnni(codes, pairs, blocks, wpair, nq, out);
  if (kernel == Kernel::kAvx2) return integer_dots_avx2(codes, pairs, blocks, wpair, nq, out);
#endif
  integer_dots_plain(codes, pairs, blocks, wpair, nq, out);
}
}  // namespace int8

namespace {
using int8::kLanes;

void check_config(const DescriptorIndexConfig& c) {
  if (c.descriptor_storage != "float" && c.descriptor_storage != "int8")
    throw ConfigError("descriptor_storage '" + c.descriptor_storage + "' is not one of: float int8");
  if (c.int8_distances != "integer" && c.int8_distances != "dequantised-gemm")
    throw ConfigError("int8_distances '" + c.int8_distances + "' is not one of: integer dequantised-gemm");
  if (c.int8_fit_size < 1) throw ConfigError("int8_fit_size must be at least 1, got " + std::to_string(c.int8_fit_size));
  if (!(c.int8_refit_growth == 0.0 || c.int8_refit_growth >= 1.1))
    throw ConfigError("int8_refit_growth must be 0 (never) or at least 1.1, got " + std::to_string(c.int8_refit_growth));
}

}  // namespace

DescriptorIndex::DescriptorIndex(int dim, const DescriptorIndexConfig& config)
    : dim_(dim), pairs_((dim + 1) / 2), config_(config) {
  if (dim < 0) throw InputError("DescriptorIndex: negative descriptor dimension");
  check_config(config_);
  int8_ = config_.descriptor_storage == "int8";
  integer_kernel_ = config_.int8_distances == "integer";
}

DescriptorIndex::DescriptorIndex(const DescriptorMatrix& descriptors, const DescriptorIndexConfig& config)
    : DescriptorIndex(static_cast<int>(descriptors.rows()), config) {
  size_ = static_cast<std::size_t>(descriptors.cols());
  data_ = descriptors;
  sq_norms_ = descriptors.colwise().squaredNorm().transpose();
  if (int8_ && size_ >= static_cast<std::size_t>(config_.int8_fit_size)) fit();
}

DescriptorIndex DescriptorIndex::from_codes(const DescriptorQuantiser& quantiser, const std::vector<std::int8_t>& codes,
                                            const DescriptorIndexConfig& config, std::size_t values_clamped) {
  const std::string problem = quantiser.problem();
  if (!problem.empty()) throw InputError("DescriptorIndex: unusable quantiser: " + problem);
  if (quantiser.dim() == 0 || codes.size() % std::size_t(quantiser.dim()) != 0)
    throw InputError("DescriptorIndex: " + std::to_string(codes.size()) + " codes for descriptors of " +
                     std::to_string(quantiser.dim()) + " values");
  DescriptorIndexConfig c = config;
  c.descriptor_storage = "int8";
  DescriptorIndex out(quantiser.dim(), c);
  const std::size_t n = codes.size() / std::size_t(quantiser.dim());
  out.quantised_ = true;
  out.quantiser_ = quantiser;
  out.size_ = n;
  out.codes_.assign((n + kLanes - 1) / kLanes * kLanes * 2 * std::size_t(out.pairs_), 0);
  out.sq_norms_.resize(static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < n; ++i) {
    const std::int8_t* c8 = codes.data() + i * std::size_t(out.dim_);
    out.store_codes(i, c8);
    out.sq_norms_[static_cast<Eigen::Index>(i)] = quantiser.decode(c8).squaredNorm();
  }
  out.clamped_ = values_clamped;
  out.size_at_fit_ = n;
  out.seen_lo_ = quantiser.lo();
  out.seen_hi_ = quantiser.hi();
  return out;
}

std::size_t DescriptorIndex::code_offset(std::size_t index, int d) const {
  const std::size_t block = index / kLanes, lane = index % kLanes;
  return block * kLanes * 2 * std::size_t(pairs_) + std::size_t(d / 2) * 2 * kLanes + lane * 2 + std::size_t(d % 2);
}

void DescriptorIndex::store_codes(std::size_t index, const std::int8_t* codes) {
  const std::size_t need = (index / kLanes + 1) * kLanes * 2 * std::size_t(pairs_);
  if (codes_.size() < need) codes_.resize(need, 0);
  for (int d = 0; d < dim_; ++d) codes_[code_offset(index, d)] = codes[d];
}

void DescriptorIndex::codes(std::uint32_t index, std::int8_t* out) const {
  if (!quantised_ || index >= size_)
    throw InputError("DescriptorIndex::codes: entry " + std::to_string(index) + " of " + std::to_string(size_) +
                     (quantised_ ? "" : " (the index holds no codes)"));
  for (int d = 0; d < dim_; ++d) out[d] = codes_[code_offset(index, d)];
}

void DescriptorIndex::encode_into(std::size_t index, const Eigen::Ref<const Eigen::VectorXf>& d) {
  std::vector<std::int8_t> c(static_cast<std::size_t>(dim_));
  const std::size_t clamped = quantiser_.encode(d, c.data());
  clamped_ += clamped;
  clamped_since_fit_ += clamped;
  seen_lo_ = seen_lo_.cwiseMin(d);
  seen_hi_ = seen_hi_.cwiseMax(d);
  store_codes(index, c.data());
  if (sq_norms_.size() <= static_cast<Eigen::Index>(index))
    sq_norms_.conservativeResize(std::max<Eigen::Index>(64, 2 * static_cast<Eigen::Index>(index + 1)));
  sq_norms_[static_cast<Eigen::Index>(index)] = quantiser_.decode(c.data()).squaredNorm();
}

// Replaces the float columns (or the codes decoded with the old quantiser) by codes of `q`.
void DescriptorIndex::quantise_floats(const DescriptorQuantiser& q) {
  std::vector<std::int8_t> c(static_cast<std::size_t>(dim_));
  DescriptorMatrix values;
  if (quantised_) {
    values.resize(dim_, static_cast<Eigen::Index>(size_));
    for (std::size_t i = 0; i < size_; ++i) values.col(static_cast<Eigen::Index>(i)) = descriptor(static_cast<std::uint32_t>(i));
  } else {
    values = data_.leftCols(static_cast<Eigen::Index>(size_));
  }
  quantiser_ = q;
  codes_.assign((size_ + kLanes - 1) / kLanes * kLanes * 2 * std::size_t(pairs_), 0);
  sq_norms_.resize(std::max<Eigen::Index>(64, static_cast<Eigen::Index>(size_)));
  std::size_t clamped = 0;
  for (std::size_t i = 0; i < size_; ++i) {
    clamped += q.encode(values.col(static_cast<Eigen::Index>(i)), c.data());
    store_codes(i, c.data());
    sq_norms_[static_cast<Eigen::Index>(i)] = q.decode(c.data()).squaredNorm();
  }
  clamped_ += clamped;
  data_.resize(0, 0);
  quantised_ = true;
  clamped_since_fit_ = 0;
  size_at_fit_ = size_;
  seen_lo_ = q.lo();
  seen_hi_ = q.hi();
}

void DescriptorIndex::fit() {
  if (!int8_ || quantised_ || size_ == 0) return;
  quantise_floats(DescriptorQuantiser::fit(data_.leftCols(static_cast<Eigen::Index>(size_))));
}

void DescriptorIndex::refit() {
  if (!quantised_) return;
  quantise_floats(DescriptorQuantiser::from_range(quantiser_.lo().cwiseMin(seen_lo_), quantiser_.hi().cwiseMax(seen_hi_)));
  ++refits_;
}

std::uint32_t DescriptorIndex::add(const Eigen::Ref<const Eigen::VectorXf>& d) {
  if (d.size() != dim_)
    throw InputError("DescriptorIndex: descriptor of " + std::to_string(d.size()) +
                     " values added to an index of dimension " + std::to_string(dim_));
  const std::size_t i = size_;
  if (quantised_) {
    encode_into(i, d);
    ++size_;
    if (config_.int8_refit_growth > 0 && clamped_since_fit_ > 0 &&
        double(size_) >= config_.int8_refit_growth * double(size_at_fit_))
      refit();
    return static_cast<std::uint32_t>(i);
  }
  if (int8_ && !d.allFinite()) throw InputError("DescriptorIndex: a descriptor with a non-finite value");
  if (size_ == static_cast<std::size_t>(data_.cols())) {
    const Eigen::Index cap = std::max<Eigen::Index>(64, 2 * data_.cols());
    data_.conservativeResize(dim_, cap);
    sq_norms_.conservativeResize(cap);
  }
  data_.col(static_cast<Eigen::Index>(i)) = d;
  sq_norms_[static_cast<Eigen::Index>(i)] = d.squaredNorm();
  ++size_;
  if (int8_ && size_ >= static_cast<std::size_t>(config_.int8_fit_size)) fit();
  return static_cast<std::uint32_t>(i);
}

void DescriptorIndex::set(std::uint32_t index, const Eigen::Ref<const Eigen::VectorXf>& d) {
  if (index >= size_ || d.size() != dim_)
    throw InputError("DescriptorIndex::set: index " + std::to_string(index) + " or size " +
                     std::to_string(d.size()) + " out of range");
  if (quantised_) {
    encode_into(index, d);
    return;
  }
  if (int8_ && !d.allFinite()) throw InputError("DescriptorIndex: a descriptor with a non-finite value");
  data_.col(index) = d;
  sq_norms_[index] = d.squaredNorm();
}

Eigen::VectorXf DescriptorIndex::descriptor(std::uint32_t index) const {
  if (!quantised_) return data_.col(index);
  Eigen::VectorXf v(dim_);
  for (int d = 0; d < dim_; ++d) v[d] = quantiser_.zero[d] + quantiser_.scale[d] * float(codes_[code_offset(index, d)]);
  return v;
}

DescriptorIndex DescriptorIndex::subset(const std::vector<std::uint32_t>& keep) const {
  DescriptorIndex out(dim_, config_);
  for (std::uint32_t i : keep)
    if (i >= size_) throw InputError("DescriptorIndex::subset: entry " + std::to_string(i) + " of " + std::to_string(size_));
  if (!quantised_) {
    DescriptorMatrix m(dim_, static_cast<Eigen::Index>(keep.size()));
    for (std::size_t k = 0; k < keep.size(); ++k) m.col(static_cast<Eigen::Index>(k)) = data_.col(keep[k]);
    out.size_ = keep.size();
    out.data_ = std::move(m);
    out.sq_norms_ = out.data_.colwise().squaredNorm().transpose();
    return out;  // an int8 index below its fit size stays below it
  }
  out.quantised_ = true;
  out.quantiser_ = quantiser_;
  out.size_ = keep.size();
  out.codes_.assign((keep.size() + kLanes - 1) / kLanes * kLanes * 2 * std::size_t(pairs_), 0);
  out.sq_norms_.resize(std::max<Eigen::Index>(64, static_cast<Eigen::Index>(keep.size())));
  std::vector<std::int8_t> c(static_cast<std::size_t>(dim_));
  for (std::size_t k = 0; k < keep.size(); ++k) {
    codes(keep[k], c.data());
    out.store_codes(k, c.data());
    out.sq_norms_[static_cast<Eigen::Index>(k)] = sq_norms_[keep[k]];
  }
  out.clamped_ = clamped_;
  out.clamped_since_fit_ = clamped_since_fit_;
  out.size_at_fit_ = std::min(size_at_fit_, keep.size());
  out.refits_ = refits_;
  out.seen_lo_ = seen_lo_;
  out.seen_hi_ = seen_hi_;
  return out;
}

std::vector<std::vector<Neighbor>> DescriptorIndex::knn(const DescriptorMatrix& queries, std::size_t k,
                                                        const std::vector<std::uint8_t>& allowed,
                                                        std::size_t batch) const {
  if (queries.rows() != dim_ && queries.cols() > 0)
    throw InputError("DescriptorIndex::knn: queries have " + std::to_string(queries.rows()) +
                     " values, the index " + std::to_string(dim_));
  if (!allowed.empty() && allowed.size() != size_)
    throw InputError("DescriptorIndex::knn: 'allowed' has " + std::to_string(allowed.size()) +
                     " flags for " + std::to_string(size_) + " entries");
  const auto nq = static_cast<std::size_t>(queries.cols());
  std::vector<std::vector<Neighbor>> out(nq);
  if (size_ == 0 || k == 0 || nq == 0) return out;
  batch = std::max<std::size_t>(1, batch);

  const auto n = static_cast<Eigen::Index>(size_);
  // Entries are taken 1024 at a time (a multiple of the code blocks' 8): their dot products with
  // the batch's queries stay in cache for the selection.
  constexpr Eigen::Index kChunk = 1024;
  const std::size_t block_bytes = kLanes * 2 * std::size_t(pairs_);
  Eigen::MatrixXf dots;  // chunk x b
  Eigen::Matrix<std::int32_t, Eigen::Dynamic, Eigen::Dynamic> isums;
  DescriptorMatrix decoded;
  std::vector<std::int32_t> wpair;
  Eigen::VectorXf t, qz, qn;
  Eigen::ArrayXf d2;
  // The int16 query weights times 128 (the largest |code|) summed over the dimensions stay in int32.
  const auto wmax = static_cast<float>(
      std::min<long long>(32767, std::numeric_limits<std::int32_t>::max() / (128LL * 2 * std::max(1, pairs_))));
  auto less = [](const Neighbor& a, const Neighbor& c) {
    return a.distance < c.distance || (a.distance == c.distance && a.index < c.index);
  };
  std::vector<std::vector<Neighbor>> heaps;
  std::vector<float> worst;
  for (std::size_t q0 = 0; q0 < nq; q0 += batch) {
    const auto b = static_cast<Eigen::Index>(std::min(batch, nq - q0));
    const auto qb = queries.middleCols(static_cast<Eigen::Index>(q0), b);
    qn = qb.colwise().squaredNorm().transpose();
    if (quantised_ && integer_kernel_) {
      // q.m^ = q.zero + sum_d (q_d scale_d) code_d, with q_d scale_d = t w_d, w_d int16.
      t.resize(b);
      qz.resize(b);
      wpair.assign(static_cast<std::size_t>(b) * std::size_t(pairs_), 0);
      for (Eigen::Index j = 0; j < b; ++j) {
        const Eigen::VectorXf w = qb.col(j).cwiseProduct(quantiser_.scale);
        const float m = w.cwiseAbs().maxCoeff();
        t[j] = m > 0 ? m / wmax : 1.f;
        qz[j] = qb.col(j).dot(quantiser_.zero);
        for (int p = 0; p < pairs_; ++p) {
          const auto w0 = static_cast<std::int16_t>(std::nearbyint(w[2 * p] / t[j]));
          const auto w1 = 2 * p + 1 < dim_ ? static_cast<std::int16_t>(std::nearbyint(w[2 * p + 1] / t[j])) : std::int16_t{0};
          wpair[static_cast<std::size_t>(j) * std::size_t(pairs_) + std::size_t(p)] =
              static_cast<std::int32_t>(static_cast<std::uint32_t>(static_cast<std::uint16_t>(w0)) |
                                        (static_cast<std::uint32_t>(static_cast<std::uint16_t>(w1)) << 16));
        }
      }
    }
    heaps.resize(static_cast<std::size_t>(b));
    worst.assign(static_cast<std::size_t>(b), std::numeric_limits<float>::infinity());
    for (auto& h : heaps) {
      h.clear();
      h.reserve(std::min(k, size_));
    }
    for (Eigen::Index i0 = 0; i0 < n; i0 += kChunk) {
      const Eigen::Index m = std::min(kChunk, n - i0);
      const std::size_t first_block = static_cast<std::size_t>(i0) / kLanes;
      const std::size_t nb = (static_cast<std::size_t>(m) + kLanes - 1) / kLanes;
      if (!quantised_) {
        dots.noalias() = data_.middleCols(i0, m).transpose() * qb;
      } else if (integer_kernel_) {
        isums.resize(static_cast<Eigen::Index>(nb * kLanes), b);
        int8::pair_dots(codes_.data() + first_block * block_bytes, pairs_, nb, wpair.data(), static_cast<int>(b),
                        isums.data());
        dots = isums.cast<float>();
        for (Eigen::Index j = 0; j < b; ++j) dots.col(j) = (dots.col(j) * t[j]).array() + qz[j];
      } else {
        decoded.resize(dim_, static_cast<Eigen::Index>(nb * kLanes));
        for (std::size_t bb = 0; bb < nb; ++bb) {
          const std::int8_t* blk = codes_.data() + (first_block + bb) * block_bytes;
          for (int d = 0; d < dim_; ++d) {
            const float s = quantiser_.scale[d], z = quantiser_.zero[d];
            const std::int8_t* c = blk + (d / 2) * 2 * kLanes + (d % 2);
            for (int e = 0; e < kLanes; ++e) decoded(d, static_cast<Eigen::Index>(bb * kLanes) + e) = z + s * float(c[2 * e]);
          }
        }
        dots.noalias() = decoded.transpose() * qb;
      }
      const auto norms = sq_norms_.segment(i0, m).array();
      for (Eigen::Index j = 0; j < b; ++j) {
        // Squared distances of the chunk (vectorised), then the k smallest (distance, index) pairs
        // of query j in a max-heap. Indices rise, so a candidate enters a full heap only when
        // strictly closer than its worst (ties keep the lower index): the result is that of
        // sorting every candidate, at O(n) cost.
        d2 = ((qn[j] + norms) - 2.f * dots.col(j).head(m).array()).max(0.f);
        auto& heap = heaps[static_cast<std::size_t>(j)];
        float& w = worst[static_cast<std::size_t>(j)];
        // Every index from 0 to n-1 is a candidate (the original release skipped index 0).
        for (Eigen::Index i = 0; i < m; ++i) {
          if (!(d2[i] < w)) continue;  // w is infinite until the heap holds k
          if (!allowed.empty() && !allowed[static_cast<std::size_t>(i0 + i)]) continue;
          const Neighbor c{static_cast<std::uint32_t>(i0 + i), d2[i]};
          if (heap.size() < k) {
            heap.push_back(c);
            std::push_heap(heap.begin(), heap.end(), less);
            if (heap.size() == k) w = heap.front().distance;
          } else {
            std::pop_heap(heap.begin(), heap.end(), less);
            heap.back() = c;
            std::push_heap(heap.begin(), heap.end(), less);
            w = heap.front().distance;
          }
        }
      }
    }
    for (Eigen::Index j = 0; j < b; ++j) {
      auto& heap = heaps[static_cast<std::size_t>(j)];
      std::sort_heap(heap.begin(), heap.end(), less);
      auto& res = out[q0 + static_cast<std::size_t>(j)];
      res = heap;
      for (auto& r : res) r.distance = std::sqrt(r.distance);
    }
  }
  return out;
}

}  // namespace segmap::recognition
