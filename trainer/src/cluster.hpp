#pragma once
// The process group of a distributed run as the training loop sees it (private to trainer/src: it
// brings ATen types; c10d and Gloo stay inside distributed.cpp). Every collective waits at most
// DistributedConfig::timeout_s and turns any failure into one DistributedError naming the rank at fault.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <ATen/core/Tensor.h>

#include "segmap/io/binary.hpp"
#include "segmap/trainer/distributed.hpp"

namespace segmap::trainer {


class Cluster {
 public:
  Cluster(const Launch& launch, const DistributedConfig& cfg);
  ~Cluster();
  Cluster(const Cluster&) = delete;
  Cluster& operator=(const Cluster&) = delete;

  int rank() const { return rank_; }
  int size() const { return size_; }

  /// Rank 0's values into every rank's tensors, in place.
  void broadcast(std::vector<at::Tensor>& tensors);
  /// Rank 0's bytes to every rank (`bytes` is replaced on the others).
  void broadcast_bytes(std::string& bytes);
  /// Element-wise sums over the ranks, in place (double precision).
  void allreduce_sum(std::vector<double>& values);
  /// One value from every rank, in rank order.
  std::vector<std::int64_t> allgather(std::int64_t value);
  /// Replaces every defined gradient of `params` and every tensor of `buffers` by the sum over ranks of
  /// weight x its local value (weight: this rank's share of the global batch), in buckets of about
  /// bucket_mb; all buckets are in flight together.
  void average_gradients(const std::vector<at::Tensor>& params, const std::vector<at::Tensor>& buffers,
                         double weight);

  /// The same with the all-reduces overlapping the backward pass (distributed.overlap): watch_gradients
  /// once registers a hook on every parameter; between begin_step and end_step each bucket (parameters in
  /// reverse order, the order backward produces them) is all-reduced as soon as its last gradient arrives;
  /// end_step reduces what is left (parameters without a gradient count as zeros) and `buffers`, waits, and
  /// writes the sums into the gradients. Same values as average_gradients.
  void watch_gradients(const std::vector<at::Tensor>& params);
  void begin_step(double weight);
  void end_step(const std::vector<at::Tensor>& params, const std::vector<at::Tensor>& buffers);
  void barrier();

  /// See report_failure() in distributed.hpp.
  void publish_error(const std::string& message) noexcept;
  CommStats take_stats();

  struct Impl;

 private:
  /// The sum over ranks of weight x each tensor, in place, in buckets of about bucket_mb of one dtype, all
  /// in flight together (flat buffers kept from call to call). Returns the bytes all-reduced.
  double allreduce_in_buckets(const std::vector<at::Tensor>& tensors, double weight);

  int rank_ = 0, size_ = 1;
  std::unique_ptr<Impl> impl_;
  double allreduce_s_ = 0, allreduce_bytes_ = 0;
  std::size_t steps_ = 0;
};

}  // namespace segmap::trainer
