#pragma once
// Internal to segmap_trainer (not installed): what training.cpp shares with semantic_head.cpp.

#include <filesystem>
#include <vector>

#include "segmap/trainer/training.hpp"

namespace torch::jit {
struct Module;
}

namespace segmap::trainer::detail {

/// Trains the semantic head of `m` on its frozen descriptors (70/30 split by segment), writes
/// out_dir/semantic_metrics.csv and sets the module's `semantic_trained` attribute.
std::vector<SemanticMetrics> train_semantic_head(torch::jit::Module& m, const TrainConfig& cfg,
                                                 const dataset::SegmentDataset& data,
                                                 const std::filesystem::path& out_dir, const TrainCallbacks& cb);

}  // namespace segmap::trainer::detail
