#pragma once
#include "segmap/dataset/segment_dataset.hpp"

namespace segmap::tools {

/// Concatenates datasets: sequences, observations, correspondences and merges are appended
/// with their indices shifted; class ids stay distinct (b's classes follow a's).
dataset::SegmentDataset merge_datasets(const std::vector<dataset::SegmentDataset>& parts);

}  // namespace segmap::tools
