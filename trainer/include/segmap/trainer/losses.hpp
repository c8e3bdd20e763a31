#pragma once
// The training losses of the descriptor (paper, Section "descriptor").

#include <ATen/ATen.h>

namespace segmap::trainer {

/// Weighted binary cross entropy from logits: -mean(gamma t log s(z) + (1-gamma)(1-t) log(1-s(z))).
at::Tensor weighted_bce_with_logits(const at::Tensor& logits, const at::Tensor& target, double gamma);

/// Softmax cross entropy over the rows whose label is >= 0 (0 when none is). With label smoothing e the
/// target is (1 - e) x one-hot + e x uniform over all classes.
at::Tensor classification_loss(const at::Tensor& logits, const at::Tensor& labels, double label_smoothing = 0.0);

/// Pairwise Euclidean distances of the rows of `x` ([N,N]), with a gradient-safe sqrt.
at::Tensor pairwise_distances(const at::Tensor& x);

/// Batch-hard triplet loss (Hermans et al. 2017): for every anchor with at least one positive and one
/// negative in the batch, relu(margin + max_pos d - min_neg d); the mean over those anchors (0 if none).
at::Tensor batch_hard_triplet_loss(const at::Tensor& descriptors, const at::Tensor& labels, double margin);

/// The same with a cross-batch memory: the rows of `memory` (no gradient) with `memory_labels` count as
/// further positives (same label) and negatives (another label) of every anchor. An empty memory gives
/// batch_hard_triplet_loss.
at::Tensor batch_hard_triplet_loss(const at::Tensor& descriptors, const at::Tensor& labels, double margin,
                                   const at::Tensor& memory, const at::Tensor& memory_labels);

/// The latest training samples' descriptors and labels, at most `capacity` rows (oldest dropped).
class TripletMemory {
 public:
  explicit TripletMemory(int64_t capacity) : capacity_(capacity) {}
  int64_t capacity() const { return capacity_; }
  int64_t size() const { return descriptors_.defined() ? descriptors_.size(0) : 0; }
  const at::Tensor& descriptors() const { return descriptors_; }
  const at::Tensor& labels() const { return labels_; }
  /// Appends the rows with a label >= 0 (detached, float), then keeps the latest `capacity`.
  void push(const at::Tensor& descriptors, const at::Tensor& labels);
  void clear() { descriptors_ = at::Tensor(), labels_ = at::Tensor(); }

 private:
  int64_t capacity_;
  at::Tensor descriptors_, labels_;
};

}  // namespace segmap::trainer
