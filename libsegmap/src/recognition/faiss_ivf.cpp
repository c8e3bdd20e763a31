// The FAISS backend of ApproximateIndex: IVF with 8-bit scalar-quantised codes or product-quantised
// codes (faiss_ivf.hpp).
// The only file of libsegmap that includes FAISS; compiled only when CMake found it.

#include "faiss_ivf.hpp"

#include <algorithm>

#include <omp.h>

#include <faiss/IndexFlat.h>
#include <faiss/IndexIVFPQ.h>
#include <faiss/clone_index.h>
#include <faiss/IndexScalarQuantizer.h>
#include <faiss/impl/AuxIndexStructures.h>
#include <faiss/impl/FaissException.h>
#include <faiss/impl/IDSelector.h>
#include <faiss/impl/io.h>
#include <faiss/index_io.h>
#include <faiss/invlists/DirectMap.h>
#include <faiss/invlists/InvertedLists.h>

#include "segmap/common/error.hpp"

namespace segmap::recognition {
namespace {
using idx_t = faiss::Index::idx_t;

// FAISS's message on one line (errors are one line, naming the file).
std::string one_line(const char* what) {
  std::string s = what;
  std::replace(s.begin(), s.end(), '\n', ' ');
  return s;
}

// FAISS opens an OpenMP parallel region in every add; for one vector (the online map's
// insertions) the region costs more than the work, and on a loaded machine
// each one waits for a descheduled worker, far slower than the same work on one thread.
// Such calls run on the calling thread alone (omp_set_num_threads affects only this thread's next
// regions; restored after).
class OneThread {
 public:
  explicit OneThread(bool on) : on_(on), before_(omp_get_max_threads()) {
    if (on_) omp_set_num_threads(1);
  }
  ~OneThread() {
    if (on_) omp_set_num_threads(before_);
  }
  OneThread(const OneThread&) = delete;
  OneThread& operator=(const OneThread&) = delete;

 private:
  bool on_;
  int before_;
};

// IVF-PQ's precomputed distance tables (nlist x pq_bytes x 256 floats: 32 MB for 1024 lists of
// 32-byte codes, 33 bytes a segment at 1M) trade memory for speed: on with pq_precomputed_tables.
void apply_pq_tables(faiss::IndexIVF* index, bool tables) {
  auto* pq = dynamic_cast<faiss::IndexIVFPQ*>(index);
  if (!pq) return;
  if (tables) {
    pq->use_precomputed_table = 0;  // FAISS's heuristic: tables when below its size limit
    pq->precompute_table();
  } else {
    pq->use_precomputed_table = -1;
    pq->precomputed_table.resize(0);  // AlignedTable::clear() only zeroes
  }
}

class FaissIvf final : public ApproximateIndex::Faiss {
 public:
  FaissIvf(std::unique_ptr<faiss::IndexIVF> index, int nprobe) : index_(std::move(index)), nprobe_(nprobe) {}

  void add(const float* x, std::size_t n) override {
    OneThread one(n < 1024);
    index_->add(idx_t(n), x);  // ids ntotal, ntotal + 1, ...: the direct map's array grows with them
  }

  std::size_t size() const override { return std::size_t(index_->ntotal); }

  void reconstruct(std::int64_t id, float* out) const override { index_->reconstruct(idx_t(id), out); }

  std::unique_ptr<ApproximateIndex::Faiss> subset(const std::vector<std::int64_t>& new_id, std::size_t kept) const override {
    const faiss::IndexIVF& src = *index_;
    // An empty index with the same training (coarse centres, SQ8 ranges or PQ codebooks): a copy, emptied.
    std::unique_ptr<faiss::IndexIVF> out = empty_copy();
    // The kept codes, list by list in their order, under their new ids.
    for (std::size_t l = 0; l < src.nlist; ++l) {
      const std::size_t n = src.invlists->list_size(l);
      if (n == 0) continue;
      faiss::InvertedLists::ScopedIds ids(src.invlists, l);
      faiss::InvertedLists::ScopedCodes codes(src.invlists, l);
      for (std::size_t j = 0; j < n; ++j) {
        const idx_t old = ids[j];
        if (old < 0 || std::size_t(old) >= new_id.size() || new_id[std::size_t(old)] < 0) continue;
        out->invlists->add_entry(l, new_id[std::size_t(old)], codes.get() + j * src.code_size);
      }
    }
    out->ntotal = idx_t(kept);
    out->make_direct_map(true);  // rebuilt from the lists (every new id 0 .. kept - 1 is in one list)
    return std::make_unique<FaissIvf>(std::move(out), nprobe_);
  }

  std::unique_ptr<ApproximateIndex::Faiss> clone() const override {
    return std::make_unique<FaissIvf>(copy(), nprobe_);
  }

  std::size_t code_bytes() const override { return index_->code_size; }

  std::string codes() const override {
    if (dynamic_cast<const faiss::IndexIVFPQ*>(index_.get())) return "pq" + std::to_string(index_->code_size);
    return "sq8";
  }

  void set_nprobe(int nprobe) override { nprobe_ = nprobe; }

  void search(const float* q, std::size_t nq, std::size_t k, const std::uint8_t* bitmap, std::size_t bitmap_bytes,
              float* distances, std::int64_t* ids) const override {
    faiss::SearchParametersIVF params;
    params.nprobe = std::size_t(std::min<std::size_t>(nprobe_, index_->nlist));
    std::unique_ptr<faiss::IDSelectorBitmap> sel;
    if (bitmap) {
      sel = std::make_unique<faiss::IDSelectorBitmap>(bitmap_bytes, bitmap);
      params.sel = sel.get();
    }
    std::vector<idx_t> labels(nq * k);
    // A small search (the online localizer's: ~60 queries against a map of thousands) runs on the calling
    // thread: a parallel region costs more than it saves there, and its workers, spinning after it, take
    // the core of the localizer's description worker and slow the online localizer down. Searches of about
    // 200 000 codes and more are split over queries.
    const std::size_t per_list = std::size_t(index_->ntotal) / std::max<std::size_t>(1, index_->nlist) + 1;
    OneThread one(nq * params.nprobe * per_list < 200000);
    index_->search(idx_t(nq), q, idx_t(k), distances, labels.data(), &params);
    for (std::size_t i = 0; i < nq * k; ++i) ids[i] = labels[i];
  }

  std::size_t memory_bytes() const override {
    std::size_t bytes = index_->nlist * std::size_t(index_->d) * sizeof(float);  // coarse centres
    for (std::size_t l = 0; l < index_->nlist; ++l) {
      std::size_t n = index_->invlists->list_size(l);
      bytes += n * (index_->code_size + sizeof(idx_t));
    }
    bytes += index_->direct_map.array.size() * sizeof(idx_t);  // id -> (list, offset), for reconstruct()
    if (const auto* pq = dynamic_cast<const faiss::IndexIVFPQ*>(index_.get()))
      bytes += pq->precomputed_table.size() * sizeof(float) + pq->pq.centroids.size() * sizeof(float);
    return bytes;
  }

  std::vector<std::uint8_t> serialize() const override {
    faiss::VectorIOWriter w;
    faiss::write_index(index_.get(), &w);
    return std::move(w.data);
  }

 private:
  std::unique_ptr<faiss::IndexIVF> copy() const {
    std::unique_ptr<faiss::Index> c(faiss::clone_index(index_.get()));
    auto* ivf = dynamic_cast<faiss::IndexIVF*>(c.get());
    if (!ivf) throw InputError("FAISS: the clone of the IVF index is not an IVF index");
    c.release();
    return std::unique_ptr<faiss::IndexIVF>(ivf);
  }
  // clone_index copies the lists too: emptied at once (the compaction's copy is transient).
  std::unique_ptr<faiss::IndexIVF> empty_copy() const {
    std::unique_ptr<faiss::IndexIVF> c = copy();
    c->reset();
    c->make_direct_map(false);
    return c;
  }

  std::unique_ptr<faiss::IndexIVF> index_;
  int nprobe_;
};

}  // namespace

std::unique_ptr<ApproximateIndex::Faiss> make_faiss_ivf(int dim, const float* train, std::size_t n,
                                                        const ApproximateIndexConfig& config) {
  // FAISS's k-means wants >= 39 training points a centre.
  const std::size_t nlist = std::max<std::size_t>(1, std::min<std::size_t>(std::size_t(config.nlist), n / 39));
  auto quantizer = new faiss::IndexFlatL2(dim);
  std::unique_ptr<faiss::IndexIVF> index;
  if (config.codes == "pq") {
    // pq_bytes divides dim: ApproximateIndex's constructor refused the config otherwise.
    auto pq = std::make_unique<faiss::IndexIVFPQ>(quantizer, dim, nlist, std::size_t(config.pq_bytes), 8);
    pq->pq.cp.seed = config.seed;
    pq->use_precomputed_table = config.pq_precomputed_tables ? 0 : -1;
    index = std::move(pq);
  } else {
    index = std::make_unique<faiss::IndexIVFScalarQuantizer>(quantizer, dim, nlist, faiss::ScalarQuantizer::QT_8bit,
                                                             faiss::METRIC_L2);
  }
  index->own_fields = true;
  index->cp.seed = config.seed;
  index->cp.niter = 20;
  index->cp.max_points_per_centroid = 1 << 30;  // train on all of the given sample
  try {
    index->train(idx_t(n), train);
  } catch (const faiss::FaissException& e) {
    throw InputError("FAISS IVF training failed: " + one_line(e.what()));
  }
  index->make_direct_map(true);  // descriptor(): id -> (list, offset), 8 bytes an entry
  return std::make_unique<FaissIvf>(std::move(index), config.nprobe);
}

std::unique_ptr<ApproximateIndex::Faiss> load_faiss_ivf(const std::vector<std::uint8_t>& blob, int dim,
                                                        const ApproximateIndexConfig& config,
                                                        const std::string& path) {
  faiss::VectorIOReader r;
  r.data = blob;
  std::unique_ptr<faiss::Index> index;
  try {
    index.reset(faiss::read_index(&r));
  } catch (const std::exception& e) {  // faiss::FaissException, or std::bad_alloc on absurd sizes
    throw InputError(path + ": the FAISS index cannot be read (" + one_line(e.what()) + ")");
  }
  auto* ivf = dynamic_cast<faiss::IndexIVF*>(index.get());
  auto* sq = dynamic_cast<faiss::IndexIVFScalarQuantizer*>(index.get());
  auto* pq = dynamic_cast<faiss::IndexIVFPQ*>(index.get());
  const bool known = (sq && sq->sq.qtype == faiss::ScalarQuantizer::QT_8bit) || (pq && pq->pq.nbits == 8);
  if (!ivf || !known || ivf->d != dim)
    throw InputError(path + ": the FAISS index is not an IVF-SQ8 or IVF-PQ index of " + std::to_string(dim) +
                     "-d vectors");
  if (ivf->direct_map.type != faiss::DirectMap::Array) {
    try {
      ivf->set_direct_map_type(faiss::DirectMap::Array);
    } catch (const faiss::FaissException& e) {
      throw InputError(path + ": the FAISS index's ids are not 0 to " + std::to_string(ivf->ntotal - 1) + " (" +
                       one_line(e.what()) + ")");
    }
  }
  index.release();
  apply_pq_tables(ivf, config.pq_precomputed_tables);
  return std::make_unique<FaissIvf>(std::unique_ptr<faiss::IndexIVF>(ivf), config.nprobe);
}

}  // namespace segmap::recognition
