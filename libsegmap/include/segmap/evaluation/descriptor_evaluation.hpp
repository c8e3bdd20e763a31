#pragma once
// The parts of segmap-eval's descriptor evaluation (docs/evaluation.md) that are not ROC or
// retrieval (roc.hpp, retrieval.hpp): describing a dataset's observations through a describer,
// the completeness bin of each positive pair, the decoder's reconstruction ratio over a sample of
// observations, and the semantic head's confusion matrix.

#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <utility>
#include <vector>

#include "segmap/common/descriptor_matrix.hpp"
#include "segmap/dataset/segment_dataset.hpp"
#include "segmap/description/segment_describer.hpp"

namespace segmap::evaluation {

/// The descriptors of every observation of `data`, one column each in dataset order, described
/// `chunk` observations at a time; observations with fewer than `min_points` points get a zero
/// column (the eigenvalue features need 3). `progress(done)` after each chunk, when given.
DescriptorMatrix describe_observations(const dataset::SegmentDataset& data, description::SegmentDescriber& describer,
                                       std::size_t min_points = 0, std::size_t chunk = 512,
                                       const std::function<void(std::size_t)>& progress = {});

/// How many columns of `desc` hold a NaN or infinite value.
std::size_t non_finite_columns(const DescriptorMatrix& desc);

/// Bin of each pair in [0, bins): the completeness (observation_completeness, clamped to [0, 1]) of its
/// less complete observation, in `bins` equal bins (1.0 in the last).
std::vector<std::size_t> pair_completeness_bins(const dataset::SegmentDataset& data,
                                                const std::vector<std::pair<std::uint32_t, std::uint32_t>>& pairs,
                                                std::size_t bins);

/// The mean reconstruction ratio (reconstruction_quality.hpp) of at most `max_observations`
/// observations taken at an even stride, each against its decoding at `threshold`
/// (SegmentDescriber::reconstruct; 0: as many of the most probable cells as it occupies), within one
/// voxel (the largest side of the observation's voxel at the describer's preprocessing). `desc`: the
/// describer's descriptors of every observation. 0 when there is none; Error when the describer
/// cannot reconstruct or has no preprocessing.
double mean_reconstruction_ratio(const dataset::SegmentDataset& data, description::SegmentDescriber& describer,
                                 const DescriptorMatrix& desc, double threshold, std::size_t max_observations);

/// The semantic head scored against the labels: predictions of the labelled (semantic != 0)
/// observations of the validation split.
struct SemanticScore {
  std::size_t observations = 0;
  std::size_t correct = 0;
  std::map<std::pair<int, int>, std::size_t> confusion;  ///< (true class, predicted class) -> count
  double accuracy() const { return observations ? double(correct) / double(observations) : 0.0; }
};
/// `predicted`: a class (SegmentClass value) per observation of `data`; Error on another count.
SemanticScore semantic_score(const dataset::SegmentDataset& data, const std::vector<int>& predicted);

}  // namespace segmap::evaluation
