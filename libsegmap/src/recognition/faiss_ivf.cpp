// The FAISS backend of ApproximateIndex: IVF with 8-bit scalar-quantised codes (faiss_ivf.hpp).
// The only file of libsegmap that includes FAISS; compiled only when CMake found it.

#include "faiss_ivf.hpp"

#include <algorithm>

#include <omp.h>

#include <faiss/IndexFlat.h>
#include <faiss/IndexScalarQuantizer.h>
#include <faiss/impl/AuxIndexStructures.h>
#include <faiss/impl/FaissException.h>
#include <faiss/impl/IDSelector.h>
#include <faiss/impl/io.h>
#include <faiss/index_io.h>

#include "segmap/common/error.hpp"

namespace segmap::recognition {
namespace {
using idx_t = faiss::Index::idx_t;

// FAISS opens an OpenMP parallel region in every add and remove_ids; for one vector (the online
// map's insertions) or one removal the region costs more than the work, and on a loaded machine
// each one waits for a descheduled worker (test: 0.5 s with one thread against 7-29 s with two).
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

class FaissIvf final : public ApproximateIndex::Faiss {
 public:
  FaissIvf(std::unique_ptr<faiss::IndexIVFScalarQuantizer> index, int nprobe) : index_(std::move(index)), nprobe_(nprobe) {}

  void add(const float* x, std::size_t n, std::int64_t first_id) override {
    std::vector<idx_t> ids(n);
    for (std::size_t i = 0; i < n; ++i) ids[i] = first_id + std::int64_t(i);
    OneThread one(n < 1024);
    index_->add_with_ids(idx_t(n), x, ids.data());
  }

  void remove(std::int64_t id) override {
    idx_t one = id;
    faiss::IDSelectorBatch sel(1, &one);
    OneThread single(true);
    index_->remove_ids(sel);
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
    index_->search(idx_t(nq), q, idx_t(k), distances, labels.data(), &params);
    for (std::size_t i = 0; i < nq * k; ++i) ids[i] = labels[i];
  }

  std::size_t memory_bytes() const override {
    std::size_t bytes = index_->nlist * std::size_t(index_->d) * sizeof(float);  // coarse centres
    for (std::size_t l = 0; l < index_->nlist; ++l) {
      std::size_t n = index_->invlists->list_size(l);
      bytes += n * (index_->code_size + sizeof(idx_t));
    }
    return bytes;
  }

  std::vector<std::uint8_t> serialize() const override {
    faiss::VectorIOWriter w;
    faiss::write_index(index_.get(), &w);
    return std::move(w.data);
  }

 private:
  std::unique_ptr<faiss::IndexIVFScalarQuantizer> index_;
  int nprobe_;
};

}  // namespace

std::unique_ptr<ApproximateIndex::Faiss> make_faiss_ivf(int dim, const float* train, std::size_t n,
                                                        const ApproximateIndexConfig& config) {
  // FAISS's k-means wants >= 39 training points a centre.
  const std::size_t nlist = std::max<std::size_t>(1, std::min<std::size_t>(std::size_t(config.nlist), n / 39));
  auto quantizer = new faiss::IndexFlatL2(dim);
  auto index = std::make_unique<faiss::IndexIVFScalarQuantizer>(quantizer, dim, nlist,
                                                                faiss::ScalarQuantizer::QT_8bit, faiss::METRIC_L2);
  index->own_fields = true;
  index->cp.seed = config.seed;
  index->cp.niter = 20;
  index->cp.max_points_per_centroid = 1 << 30;  // train on all of the given sample
  try {
    index->train(idx_t(n), train);
  } catch (const faiss::FaissException& e) {
    throw InputError(std::string("FAISS IVF training failed: ") + e.what());
  }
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
  } catch (const faiss::FaissException& e) {
    throw InputError(path + ": the FAISS index cannot be read (" + e.what() + ")");
  } catch (const std::exception& e) {
    throw InputError(path + ": the FAISS index cannot be read (" + e.what() + ")");
  }
  auto* ivf = dynamic_cast<faiss::IndexIVFScalarQuantizer*>(index.get());
  if (!ivf || ivf->d != dim)
    throw InputError(path + ": the FAISS index is not an IVF-SQ8 index of " + std::to_string(dim) + "-d vectors");
  index.release();
  return std::make_unique<FaissIvf>(std::unique_ptr<faiss::IndexIVFScalarQuantizer>(ivf), config.nprobe);
}

}  // namespace segmap::recognition
