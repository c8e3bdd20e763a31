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
  /// Appends n vectors (dim floats each, contiguous) with ids first_id, first_id + 1, ...
  virtual void add(const float* x, std::size_t n, std::int64_t first_id) = 0;
  virtual void remove(std::int64_t id) = 0;
  virtual void set_nprobe(int nprobe) = 0;
  /// k results a query: squared L2 distances and ids (-1: none). `bitmap` (one bit an id, ceil(n_ids / 8)
  /// bytes) selects the ids that may be returned; null: all.
  virtual void search(const float* q, std::size_t nq, std::size_t k, const std::uint8_t* bitmap,
                      std::size_t bitmap_bytes, float* distances, std::int64_t* ids) const = 0;
  virtual std::size_t memory_bytes() const = 0;
  virtual std::vector<std::uint8_t> serialize() const = 0;
};

/// An IVF-SQ8 index trained on the n vectors `train` (dim floats each).
std::unique_ptr<ApproximateIndex::Faiss> make_faiss_ivf(int dim, const float* train, std::size_t n,
                                                        const ApproximateIndexConfig& config);
/// An index from serialize(); InputError naming `path` when FAISS rejects it or it is not IVF-SQ8 of `dim`.
std::unique_ptr<ApproximateIndex::Faiss> load_faiss_ivf(const std::vector<std::uint8_t>& blob, int dim,
                                                        const ApproximateIndexConfig& config,
                                                        const std::string& path);

}  // namespace segmap::recognition
