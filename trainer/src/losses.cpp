#include "segmap/trainer/losses.hpp"

namespace segmap::trainer {

at::Tensor weighted_bce_with_logits(const at::Tensor& logits, const at::Tensor& target, double gamma) {
  // log s(z) = -softplus(-z), log(1 - s(z)) = -softplus(z): stable for large |z|.
  const at::Tensor pos = at::softplus(-logits), neg = at::softplus(logits);
  return (gamma * target * pos + (1.0 - gamma) * (1.0 - target) * neg).mean();
}

at::Tensor classification_loss(const at::Tensor& logits, const at::Tensor& labels, double label_smoothing) {
  const at::Tensor valid = labels >= 0;
  if (valid.sum().item<int64_t>() == 0) return logits.sum() * 0.0;
  const at::Tensor lp = at::log_softmax(logits.index({valid}), 1);
  const at::Tensor nll = -lp.gather(1, labels.index({valid}).unsqueeze(1)).mean();
  if (label_smoothing <= 0) return nll;
  // Target (1 - e) one-hot + e uniform: (1 - e) nll + e mean over classes of -log p.
  return (1.0 - label_smoothing) * nll - label_smoothing * lp.mean(1).mean();
}

at::Tensor pairwise_distances(const at::Tensor& x) {
  const at::Tensor sq = (x * x).sum(1);
  const at::Tensor d2 = (sq.unsqueeze(1) + sq.unsqueeze(0) - 2.0 * at::mm(x, x.t())).clamp_min(0.0);
  // sqrt has an infinite derivative at 0 (the diagonal): shift by a tiny epsilon.
  return (d2 + 1e-12).sqrt();
}

at::Tensor batch_hard_triplet_loss(const at::Tensor& descriptors, const at::Tensor& labels, double margin) {
  const int64_t n = descriptors.size(0);
  const at::Tensor d = pairwise_distances(descriptors);
  const at::Tensor same = labels.unsqueeze(1) == labels.unsqueeze(0);
  const at::Tensor eye = at::eye(n, same.options());
  const at::Tensor pos_mask = same.logical_and(eye.logical_not());
  const at::Tensor neg_mask = same.logical_not();
  const at::Tensor big = d.max().detach() + 1.0;
  const at::Tensor hardest_pos = at::where(pos_mask, d, at::zeros_like(d)).amax(1);
  const at::Tensor hardest_neg = at::where(neg_mask, d, d + big).amin(1);
  const at::Tensor valid = pos_mask.any(1).logical_and(neg_mask.any(1));
  if (valid.sum().item<int64_t>() == 0) return descriptors.sum() * 0.0;
  return at::relu(margin + hardest_pos - hardest_neg).index({valid}).mean();
}

at::Tensor batch_hard_triplet_loss(const at::Tensor& descriptors, const at::Tensor& labels, double margin,
                                   const at::Tensor& memory, const at::Tensor& memory_labels) {
  if (!memory.defined() || memory.size(0) == 0) return batch_hard_triplet_loss(descriptors, labels, margin);
  const int64_t n = descriptors.size(0);
  const at::Tensor d = pairwise_distances(descriptors);
  const at::Tensor sq = (descriptors * descriptors).sum(1), sq_m = (memory * memory).sum(1);
  const at::Tensor dm =
      (sq.unsqueeze(1) + sq_m.unsqueeze(0) - 2.0 * at::mm(descriptors, memory.t())).clamp_min(0.0).add(1e-12).sqrt();
  const at::Tensor same = labels.unsqueeze(1) == labels.unsqueeze(0);
  const at::Tensor eye = at::eye(n, same.options());
  const at::Tensor pos_mask = same.logical_and(eye.logical_not()), neg_mask = same.logical_not();
  const at::Tensor m_pos = labels.unsqueeze(1) == memory_labels.unsqueeze(0), m_neg = m_pos.logical_not();
  const at::Tensor big = at::maximum(d.max(), dm.max()).detach() + 1.0;
  const at::Tensor hardest_pos = at::maximum(at::where(pos_mask, d, at::zeros_like(d)).amax(1),
                                             at::where(m_pos, dm, at::zeros_like(dm)).amax(1));
  const at::Tensor hardest_neg = at::minimum(at::where(neg_mask, d, d + big).amin(1), at::where(m_neg, dm, dm + big).amin(1));
  const at::Tensor valid = pos_mask.any(1).logical_or(m_pos.any(1)).logical_and(neg_mask.any(1).logical_or(m_neg.any(1)));
  if (valid.sum().item<int64_t>() == 0) return descriptors.sum() * 0.0;
  return at::relu(margin + hardest_pos - hardest_neg).index({valid}).mean();
}

void TripletMemory::push(const at::Tensor& descriptors, const at::Tensor& labels) {
  if (capacity_ <= 0) return;
  const at::Tensor keep = labels >= 0;
  const at::Tensor d = descriptors.detach().to(at::kFloat).index({keep}).clone(), l = labels.index({keep}).clone();
  descriptors_ = descriptors_.defined() ? at::cat({descriptors_, d}, 0) : d;
  labels_ = labels_.defined() ? at::cat({labels_, l}, 0) : l;
  if (descriptors_.size(0) > capacity_) {
    const int64_t drop = descriptors_.size(0) - capacity_;
    descriptors_ = descriptors_.narrow(0, drop, capacity_).clone();
    labels_ = labels_.narrow(0, drop, capacity_).clone();
  }
}

}  // namespace segmap::trainer
