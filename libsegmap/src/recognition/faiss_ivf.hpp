#pragma once
// Internal to libsegmap: the FAISS backend of ApproximateIndex, with no FAISS type in sight.
// Defined in faiss_ivf.cpp, compiled only when CMake found FAISS (SEGMAP_HAVE_FAISS).

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "segmap/recognition/approximate_index.hpp"

namespace segmap::recognition {

class ApproximateIndex::Faiss {
 public:
  virtual ~Faiss() = default;
  /// Appends n vectors (dim floats each, contiguous) with the next ids, size(), size() + 1, ... (the
  /// direct map of descriptor() needs sequential ids).
  virtual void add(const float* x, std::size_t n) = 0;
  /// Entries held (ids 0 .. size() - 1).
  virtual std::size_t size() const = 0;
  /// Decodes entry `id` (dim floats) through the direct map.
  virtual void reconstruct(std::int64_t id, float* out) const = 0;
  /// A new index with the same lists (coarse centres, SQ8 ranges) holding the codes of `keep`
  /// renumbered 0, 1, ...: new_id[old] is the new id of entry old, or -1 when dropped.
  virtual std::unique_ptr<Faiss> subset(const std::vector<std::int64_t>& new_id, std::size_t kept) const = 0;
  virtual std::unique_ptr<Faiss> clone() const = 0;
  /// Bytes of one entry's code (SQ8: dim; PQ: pq_bytes).
  virtual std::size_t code_bytes() const = 0;
  /// "sq8" or "pq<bytes>".
  virtual std::string codes() const = 0;
  virtual void set_nprobe(int nprobe) = 0;
  /// k results a query: squared L2 distances and ids (-1: none). `bitmap` (one bit an id, ceil(n_ids / 8)
  /// bytes) selects the ids that may be returned; null: all.
  virtual void search(const float* q, std::size_t nq, std::size_t k, const std::uint8_t* bitmap,
                      std::size_t bitmap_bytes, float* distances, std::int64_t* ids) const = 0;
  virtual std::size_t memory_bytes() const = 0;
  virtual std::vector<std::uint8_t> serialize() const = 0;
};

/// An empty IVF-SQ8 or IVF-PQ index (config.codes; with a direct map) trained on the n vectors `train` (dim floats each).
std::unique_ptr<ApproximateIndex::Faiss> make_faiss_ivf(int dim, const float* train, std::size_t n,
                                                        const ApproximateIndexConfig& config);
/// An index from serialize(); InputError naming `path` when FAISS rejects it, it is not IVF-SQ8 or IVF-PQ (8-bit codes) of `dim`,
/// or its ids are not 0 .. n - 1 (a direct map is made when the blob has none).
std::unique_ptr<ApproximateIndex::Faiss> load_faiss_ivf(const std::vector<std::uint8_t>& blob, int dim,
                                                        const ApproximateIndexConfig& config,
                                                        const std::string& path);

}  // namespace segmap::recognition
