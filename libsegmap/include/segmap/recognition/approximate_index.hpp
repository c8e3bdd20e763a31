#pragma once
// k-nearest-neighbour retrieval for large maps: exact search (DescriptorIndex,
// the oracle) below a size threshold, an approximate FAISS index above it. The descriptor store of
// recognition::SegmentMap (map.index.* in the localization config).
//
// Backends (`type`):
//   exact      always DescriptorIndex (today's GEMM / int8 kernel).
//   faiss-ivf  DescriptorIndex until `exact_below` entries are live (added and not removed); then an
//              inverted file (IVF, `nlist` lists, a flat coarse quantizer) trained by k-means on at
//              most `training_size` of the live entries, with 8-bit scalar-quantised codes (SQ8: 64
//              bytes a 64-d descriptor + an 8-byte id in FAISS's lists), searching `nprobe` lists. The
//              exact index is then released: above the threshold the FAISS index is the only store,
//              and descriptor() decodes an entry's SQ8 code (FAISS's direct map: 8 bytes an entry).
//   auto       faiss-ivf when libsegmap was built with FAISS, else exact.
// Why IVF-SQ8 and not HNSW: HNSW keeps 2 M neighbour ids a vector (M = 32: 256 bytes) on top of
// the vectors, over the target of 100 bytes a segment; IVF-SQ8 costs 81-82 bytes a segment
// (64 code + 8 id + 8 direct map + 1 removal flag + the centres). Recall saturates below 1, at the SQ8
// and int8 quantisation's limit (recall and latency: docs/benchmarks.md, "Approximate index").
// The lists are trained once, when the live entries reach exact_below; the index then stays
// approximate (also when removals or a compaction take it below the threshold again). A map that
// grows far past that (10x and more) keeps the lists, which lengthen (latency grows with size / nlist).
// SQ8's per-dimension ranges are those of the training sample: later values outside them are
// clamped by FAISS (not counted, unlike DescriptorIndex's int8 clamps).
//
// Ids are insertion numbers and never change (FAISS's direct map needs them sequential).
// remove() only masks an entry (O(1)): it stays in its FAISS list, and knn() never returns removed
// entries nor those flagged 0 in `allowed` (FAISS: an IDSelectorBitmap inside the scan, so masked
// entries cost no recall, only the time to skip them). subset() drops masked entries for good (the
// map's compaction): the kept codes are copied into a new index with the same lists, renumbered.
// FAISS is an optional dependency: without it (SEGMAP_HAVE_FAISS undefined in libsegmap) asking
// for faiss-ivf throws a ConfigError; FAISS headers appear only in src/recognition/faiss_ivf.cpp.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "segmap/recognition/descriptor_index.hpp"

namespace segmap::recognition {

struct ApproximateIndexConfig {
  std::string type = "exact";
  int exact_below = 100000;
  int nlist = 1024;
  int nprobe = 8;
  int training_size = 65536;
  int seed = 1234;
  std::string codes = "sq8";
  int pq_bytes = 32;
  bool pq_precomputed_tables = false;

  template <class V>
  void visit(V& v) {
    v.choice("type", type, {"exact", "auto", "faiss-ivf"},
             "Map retrieval: exact (brute force, DescriptorIndex; the default), faiss-ivf (exact below exact_below "
             "live entries, then a FAISS IVF index with 8-bit scalar-quantised codes, which becomes the map's only "
             "descriptor store; ConfigError when libsegmap was built without FAISS) or auto (faiss-ivf when built "
             "with FAISS, else exact). docs/localization.md, \"Approximate index for large maps\".");
    v.field("exact_below", exact_below,
            "faiss-ivf: search exactly while the map has fewer live entries than this; at this size the FAISS "
            "index is trained and takes over for good (latencies of both: docs/benchmarks.md, "
            "\"Approximate index\").",
            {1, 1000000000});
    v.field("nlist", nlist,
            "faiss-ivf: inverted lists (k-means centres); at most min(training_size, exact_below) / 39 are "
            "trained (FAISS wants 39 training points a centre). Default 1024: quick to train; "
            "4096 (with training_size and exact_below 262144) searches faster at 1M entries but trains "
            "far longer (docs/benchmarks.md, \"Approximate index\").",
            {1, 1000000});
    v.field("nprobe", nprobe,
            "faiss-ivf: lists scanned a query. Default 8: at 1M entries and nlist 1024 it meets the "
            "recall@64 target of 0.95 (docs/benchmarks.md, \"Approximate index\"); the cost is linear "
            "in nprobe.",
            {1, 1000000});
    v.field("training_size", training_size,
            "faiss-ivf: at most this many entries (a seeded random sample) train the lists.", {1, 100000000});
    v.field("seed", seed, "faiss-ivf: seed of the training sample and of k-means.", {0, 2147483647});
    v.choice("codes", codes, {"sq8", "pq"},
             "faiss-ivf: how an entry is coded: sq8 (one byte a value, 8-bit scalar quantiser: 64 bytes for "
             "64 values) or pq (product quantiser, pq_bytes sub-quantisers of 8 bits on the residual to the "
             "list's centre; needs min(exact_below, training_size) >= 256). docs/benchmarks.md, \"The index as the map's store\".");
    v.field("pq_bytes", pq_bytes,
            "faiss-ivf with codes: pq: bytes of an entry's code (sub-vectors; must divide the descriptor's "
            "values). Default 32: two values a byte for 64-d descriptors.",
            {1, 4096});
    v.field("pq_precomputed_tables", pq_precomputed_tables,
            "faiss-ivf with codes: pq: keep FAISS's precomputed distance tables (nlist x pq_bytes x 256 floats: "
            "32 MB with the defaults, 33 bytes a segment at 1M) for faster searches. Default false: the map's "
            "memory budget first.");
  }
};

/// True when libsegmap was built with FAISS.
bool have_faiss();

class ApproximateIndex {
 public:
  /// An empty index of `dim`-value descriptors. `exact` configures the exact index (storage
  /// float/int8). Throws ConfigError on a bad config or faiss-ivf without FAISS.
  explicit ApproximateIndex(int dim, const ApproximateIndexConfig& config = {},
                            const DescriptorIndexConfig& exact = {});
  /// An index over the entries of `exact` (all live; a loaded map file), configured by `config` (and
  /// exact.config()): faiss-ivf with at least exact_below entries trains the FAISS index at once.
  static ApproximateIndex from_exact(DescriptorIndex exact, const ApproximateIndexConfig& config);
  /// A FAISS index from faiss_blob() holding `entries` entries, all live. InputError naming `path`
  /// when FAISS rejects the blob or it holds another number of entries; ConfigError naming `path`
  /// when this build has no FAISS or `config` is bad.
  static ApproximateIndex from_faiss_blob(const std::vector<std::uint8_t>& blob, int dim, std::size_t entries,
                                          const ApproximateIndexConfig& config, const DescriptorIndexConfig& exact,
                                          const std::string& path);
  ~ApproximateIndex();
  ApproximateIndex(const ApproximateIndex&);
  ApproximateIndex& operator=(const ApproximateIndex&);
  ApproximateIndex(ApproximateIndex&&) noexcept;
  ApproximateIndex& operator=(ApproximateIndex&&) noexcept;

  int dim() const { return dim_; }
  /// Entries added (removed ones included: ids are not reused).
  std::size_t size() const { return removed_.size(); }
  std::size_t removed() const { return removed_count_; }
  /// Entries added and not removed.
  std::size_t live() const { return removed_.size() - removed_count_; }
  bool is_removed(std::uint32_t id) const { return removed_[id] != 0; }
  /// The FAISS index is in use (the live entries reached exact_below with faiss-ivf).
  bool approximate() const;
  const ApproximateIndexConfig& config() const { return config_; }
  /// The exact store's configuration (storage float / int8).
  const DescriptorIndexConfig& exact_config() const { return exact_config_; }
  /// The exact store: every entry below the threshold; empty once approximate().
  const DescriptorIndex& exact() const { return exact_; }
  /// Bytes held for the entries: exact storage (descriptor + norm) or FAISS codes + ids + direct map +
  /// centres, plus the removal flags.
  std::size_t memory_bytes() const;
  /// Bytes of one stored descriptor: the exact store's, or FAISS's code (SQ8: dim bytes; PQ: pq_bytes).
  std::size_t bytes_per_descriptor() const;
  /// How FAISS codes the entries ("sq8", "pq32", ...), read from the index itself (a loaded map's may differ
  /// from the loading config's map.index.codes); empty while the index is exact.
  std::string faiss_codes() const;

  /// Appends one entry; returns its id. Reaching exact_below live entries trains the FAISS index (O(n) once).
  std::uint32_t add(const Eigen::Ref<const Eigen::VectorXf>& descriptor);
  /// Appends every column.
  void add_all(const DescriptorMatrix& descriptors);
  /// Lists scanned a query from now on (config().nprobe); ConfigError when < 1.
  void set_nprobe(int nprobe);
  /// Masks entry `id` (never returned again; O(1): it stays in its FAISS list until subset()).
  void remove(std::uint32_t id);
  /// Entry `id` (removed ones too): the exact store's (int8: decoded), or FAISS's SQ8 code decoded.
  Eigen::VectorXf descriptor(std::uint32_t id) const;
  /// The entries `keep` (distinct ids, in that order) renumbered 0, 1, ..., none removed, with the same
  /// configuration, exact codes and quantiser, or FAISS lists and codes (the same distances).
  ApproximateIndex subset(const std::vector<std::uint32_t>& keep) const;
  /// FAISS's serialisation of the index (approximate() only; removed entries included: take a
  /// subset() of the live ones first to drop them).
  std::vector<std::uint8_t> faiss_blob() const;

  /// The k nearest (not removed, allowed) entries of every query column, ascending by distance.
  /// Exact below the threshold (DescriptorIndex::knn), approximate above it.
  std::vector<std::vector<Neighbor>> knn(const DescriptorMatrix& queries, std::size_t k,
                                         const std::vector<std::uint8_t>& allowed = {}) const;

  class Faiss;  // the FAISS backend (src/recognition/faiss_ivf.cpp)

 private:
  std::vector<std::uint8_t> mask(const std::vector<std::uint8_t>& allowed) const;
  std::vector<std::uint8_t> bitmap(const std::vector<std::uint8_t>& allowed) const;
  void start_faiss();

  int dim_ = 0;
  ApproximateIndexConfig config_;
  DescriptorIndexConfig exact_config_;
  bool use_faiss_ = false;
  DescriptorIndex exact_;
  std::unique_ptr<Faiss> faiss_;
  std::vector<std::uint8_t> removed_;
  std::size_t removed_count_ = 0;
};

}  // namespace segmap::recognition
