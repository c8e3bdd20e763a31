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

}  // namespace segmap::trainer
