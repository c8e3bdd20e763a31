#pragma once
// Exact k-nearest-neighbour retrieval of descriptors by brute force, over float or int8 storage.
//
// Squared L2 distances ||q||^2 + ||m||^2 - 2 q.m are computed for a batch of queries against the
// whole map. At 64 dimensions this beats a kd-tree at the map sizes the exact index serves (larger
// maps: approximate_index.hpp; latencies: docs/benchmarks.md, "Per-scan latency").
//
// float storage (4 bytes a value): q.m by an Eigen GEMM; exact. The oracle of the int8 mode.
// int8 storage (1 byte a value): the entries are held as floats until the index has
// `int8_fit_size` entries; then a per-dimension quantiser (descriptor_quantiser.hpp) is fitted to
// them and only their int8 codes are kept. The distances are those to the decoded entries m^
// (||m - m^|| <= quantiser().error_bound()); q.m^ = q.zero + sum_d (q_d scale_d) code_d is
// computed with the query weights q_d scale_d rounded to int16 (one scale per query) and integer
// multiply-adds (`int8_distances: integer`: AVX-512 VNNI or AVX2 when the CPU has them, else the
// same exact integer sums in plain C++; int8_dots.hpp), or by decoding blocks of entries to float
// and one GEMM per block (`dequantised-gemm`). Both paths take 1024 entries at a time and keep the
// k nearest of each query in a heap.
// Later adds clamp values outside the fitted range and count them (values_clamped()); when the
// index has grown by `int8_refit_growth` since the last fit and values were clamped since, the
// quantiser is refitted to the union of its range and the values seen since, and the stored codes
// are re-encoded from their decoded values (each refit adds at most half a new step to an old
// entry's error). The codes are stored in blocks of 8 entries, dimension pairs interleaved, the
// layout of the integer kernel.

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "segmap/common/descriptor_matrix.hpp"
#include "segmap/recognition/descriptor_quantiser.hpp"

namespace segmap::recognition {

/// One retrieved map entry.
struct Neighbor {
  std::uint32_t index = 0;  ///< column of the map
  float distance = 0.f;     ///< L2 distance in descriptor space
};

/// How an index stores its descriptors (in the localization config: `map.<key>`).
struct DescriptorIndexConfig {
  std::string descriptor_storage = "int8";
  int int8_fit_size = 256;
  double int8_refit_growth = 2.0;
  std::string int8_distances = "integer";

  template <class V>
  void visit(V& v) {
    v.choice("descriptor_storage", descriptor_storage, {"float", "int8"},
             "Map descriptors in memory and in saved map files: float (4 bytes a value, exact) or int8 (1 byte "
             "a value, a per-dimension scale and zero point fitted to the map's own descriptors). Default int8: "
             "it localized as well as float in the measured runs, at a quarter of the memory "
             "(docs/localization.md, \"int8 descriptors\").");
    v.field("int8_fit_size", int8_fit_size,
            "int8: the map holds its first descriptors as floats and fits the quantiser when it has this many "
            "(below it the map is held and saved as floats; codes loaded from an int8 map file are kept, "
            "whatever their number).",
            {1, 100000000});
    v.field("int8_refit_growth", int8_refit_growth,
            "int8: refit the quantiser when the map has grown by this factor since the last fit and values "
            "outside its range were clamped since (0: never refit; otherwise at least 1.1).",
            {0.0, 1e6});
    v.choice("int8_distances", int8_distances, {"integer", "dequantised-gemm"},
             "int8: distances by integer multiply-adds of the codes with int16-rounded query weights, or by "
             "decoding blocks of entries to float and a GEMM (docs/benchmarks.md, \"int8 descriptors\").");
  }
};

class DescriptorIndex {
 public:
  /// An empty index of descriptors of `dim` values. Throws ConfigError on a bad config.
  explicit DescriptorIndex(int dim = 0, const DescriptorIndexConfig& config = {});
  /// An index over the columns of `descriptors` (int8: quantised at once when there are at least
  /// int8_fit_size columns).
  explicit DescriptorIndex(const DescriptorMatrix& descriptors, const DescriptorIndexConfig& config = {});
  /// An int8 index over stored codes (a map file): `codes` holds dim values per entry, entry after
  /// entry. Throws InputError when the quantiser is unusable or the sizes disagree.
  static DescriptorIndex from_codes(const DescriptorQuantiser& quantiser, const std::vector<std::int8_t>& codes,
                                    const DescriptorIndexConfig& config, std::size_t values_clamped = 0);

  int dim() const { return dim_; }
  std::size_t size() const { return size_; }
  const DescriptorIndexConfig& config() const { return config_; }
  /// The configured storage is int8 (quantised() or not yet).
  bool int8() const { return int8_; }
  /// The codes are stored (int8 and fitted); then quantiser() is the fitted quantiser.
  bool quantised() const { return quantised_; }
  const DescriptorQuantiser& quantiser() const { return quantiser_; }
  /// Bytes of one stored descriptor: dim (quantised) or 4 dim.
  std::size_t bytes_per_descriptor() const { return std::size_t(dim_) * (quantised_ ? 1 : 4); }
  /// Values clamped by add(), set() and refits since the codes were first fitted (with from_codes:
  /// plus the count it was given).
  std::size_t values_clamped() const { return clamped_; }
  /// Times the quantiser was refitted.
  std::size_t refits() const { return refits_; }

  /// Appends one entry (amortised O(dim)); returns its index. Throws InputError on a wrong size
  /// (and, int8, on a non-finite value).
  std::uint32_t add(const Eigen::Ref<const Eigen::VectorXf>& descriptor);
  /// Overwrites entry `index`.
  void set(std::uint32_t index, const Eigen::Ref<const Eigen::VectorXf>& descriptor);
  /// Entry `index` (int8: decoded).
  Eigen::VectorXf descriptor(std::uint32_t index) const;
  /// The dim() codes of entry `index` (quantised() only).
  void codes(std::uint32_t index, std::int8_t* out) const;

  /// int8: fits the quantiser to the entries now, whatever their number (no-op when already
  /// quantised, when float, or when empty).
  void fit();
  /// int8 and quantised: refits to the union of the quantiser's range and the values added since
  /// the last fit, re-encoding the stored codes. No-op otherwise.
  void refit();
  /// The entries `keep` (in that order) with the same storage, quantiser and codes.
  DescriptorIndex subset(const std::vector<std::uint32_t>& keep) const;

  /// The k nearest entries of every query column, ascending by distance (ties by index).
  /// `allowed`, when non-empty, has one flag per entry; entries flagged 0 are never returned.
  /// Fewer than k are returned when fewer entries are allowed. `batch` queries share a GEMM.
  std::vector<std::vector<Neighbor>> knn(const DescriptorMatrix& queries, std::size_t k,
                                         const std::vector<std::uint8_t>& allowed = {},
                                         std::size_t batch = 256) const;

 private:
  std::size_t code_offset(std::size_t index, int d) const;
  void store_codes(std::size_t index, const std::int8_t* codes);
  void encode_into(std::size_t index, const Eigen::Ref<const Eigen::VectorXf>& d);
  void quantise_floats(const DescriptorQuantiser& q);

  int dim_ = 0;
  int pairs_ = 0;  // dimension pairs (dim rounded up to even, halved)
  std::size_t size_ = 0;
  DescriptorIndexConfig config_;
  bool int8_ = false;
  bool integer_kernel_ = true;
  bool quantised_ = false;
  DescriptorMatrix data_;       // float storage (or int8 before the fit): dim x capacity; the first size_ columns are used
  std::vector<std::int8_t> codes_;  // quantised: blocks of 8 entries x pairs_ x 2 codes
  DescriptorQuantiser quantiser_;
  Eigen::VectorXf sq_norms_;    // capacity; of the decoded entries when quantised
  std::size_t clamped_ = 0, clamped_since_fit_ = 0, size_at_fit_ = 0, refits_ = 0;
  Eigen::VectorXf seen_lo_, seen_hi_;  // range of the values added since the last fit
};

}  // namespace segmap::recognition
