#include "segmap/recognition/descriptor_index.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "segmap/common/error.hpp"

namespace segmap::recognition {

DescriptorIndex::DescriptorIndex(int dim) : dim_(dim) {
  if (dim < 0) throw InputError("DescriptorIndex: negative descriptor dimension");
}

DescriptorIndex::DescriptorIndex(const DescriptorMatrix& descriptors)
    : dim_(static_cast<int>(descriptors.rows())),
      size_(static_cast<std::size_t>(descriptors.cols())),
      data_(descriptors),
      sq_norms_(descriptors.colwise().squaredNorm().transpose()) {}

std::uint32_t DescriptorIndex::add(const Eigen::Ref<const Eigen::VectorXf>& d) {
  if (d.size() != dim_)
    throw InputError("DescriptorIndex: descriptor of " + std::to_string(d.size()) +
                     " values added to an index of dimension " + std::to_string(dim_));
  if (size_ == static_cast<std::size_t>(data_.cols())) {
    const Eigen::Index cap = std::max<Eigen::Index>(64, 2 * data_.cols());
    data_.conservativeResize(dim_, cap);
    sq_norms_.conservativeResize(cap);
  }
  const auto i = static_cast<Eigen::Index>(size_);
  data_.col(i) = d;
  sq_norms_[i] = d.squaredNorm();
  return static_cast<std::uint32_t>(size_++);
}

void DescriptorIndex::set(std::uint32_t index, const Eigen::Ref<const Eigen::VectorXf>& d) {
  if (index >= size_ || d.size() != dim_)
    throw InputError("DescriptorIndex::set: index " + std::to_string(index) + " or size " +
                     std::to_string(d.size()) + " out of range");
  data_.col(index) = d;
  sq_norms_[index] = d.squaredNorm();
}

Eigen::Map<const Eigen::VectorXf> DescriptorIndex::descriptor(std::uint32_t index) const {
  return Eigen::Map<const Eigen::VectorXf>(data_.data() + static_cast<std::size_t>(index) * dim_, dim_);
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
  const auto map = data_.leftCols(n);
  const auto norms = sq_norms_.head(n);
  Eigen::MatrixXf dots;  // n x b
  std::vector<Neighbor> cand;
  cand.reserve(size_);
  for (std::size_t q0 = 0; q0 < nq; q0 += batch) {
    const auto b = static_cast<Eigen::Index>(std::min(batch, nq - q0));
    const auto qb = queries.middleCols(static_cast<Eigen::Index>(q0), b);
    dots.noalias() = map.transpose() * qb;
    for (Eigen::Index j = 0; j < b; ++j) {
      const float qn = qb.col(j).squaredNorm();
      cand.clear();
      // Every index from 0 to n-1 is a candidate (the original release skipped index 0).
      for (Eigen::Index i = 0; i < n; ++i) {
        if (!allowed.empty() && !allowed[static_cast<std::size_t>(i)]) continue;
        const float d2 = std::max(0.f, qn + norms[i] - 2.f * dots(i, j));
        cand.push_back({static_cast<std::uint32_t>(i), d2});
      }
      const std::size_t kk = std::min(k, cand.size());
      auto less = [](const Neighbor& a, const Neighbor& c) {
        return a.distance < c.distance || (a.distance == c.distance && a.index < c.index);
      };
      std::partial_sort(cand.begin(), cand.begin() + static_cast<std::ptrdiff_t>(kk), cand.end(), less);
      auto& res = out[q0 + static_cast<std::size_t>(j)];
      res.assign(cand.begin(), cand.begin() + static_cast<std::ptrdiff_t>(kk));
      for (auto& r : res) r.distance = std::sqrt(r.distance);
    }
  }
  return out;
}

}  // namespace segmap::recognition
