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

}  // namespace segmap::trainer
