#pragma once
// Ground truth of a segment dataset: which complete segments of different visits are the
// same piece of the world (centroids close and convex hulls overlapping, Jaccard >= p),
// the classes of the N-way classification loss, and the train/validation split.

#include <cstdint>
#include <string>
#include <vector>

#include "segmap/dataset/segment_dataset.hpp"

namespace segmap::tools {

struct CorrespondenceConfig {
  double max_centroid_distance_m = 3.0;  // paper: 3 m
  double min_time_gap_s = 30.0;          // complete observations closer in time are the same visit
  double min_jaccard = 0.3;              // paper: p = 0.3
  template <class V>
  void visit(V& v) {
    v.field("max_centroid_distance_m", max_centroid_distance_m,
            "Candidate pairs: complete observations whose centroids are this close [m].", {0.0, 100.0});
    v.field("min_time_gap_s", min_time_gap_s,
            "Candidate pairs must be this far apart in time, i.e. from different visits [s].", {0.0, 1e6});
    v.field("min_jaccard", min_jaccard,
            "A candidate is a correspondence when the Jaccard index of the two 3D convex hulls is at least this.",
            {0.0, 1.0});
  }
};

struct ClassConfig {
  double min_completeness = 0.05;        // observations under 5 % of the final size are not trained on
  std::int32_t min_observations = 2;     // classes with fewer observations are not trained on
  double validation_fraction = 1.0 / 3;  // of correspondences, and of observations of each class
  std::uint64_t seed = 0;
  template <class V>
  void visit(V& v) {
    v.field("min_completeness", min_completeness,
            "Observations smaller than this fraction of their track's final size get no class.", {0.0, 1.0});
    v.field("min_observations", min_observations, "Classes with fewer observations are dropped.", {1, 100000});
    v.field("validation_fraction", validation_fraction,
            "Fraction of correspondences, and of each class's observations, put in the validation split.",
            {0.0, 0.9});
    v.field("seed", seed, "Seed of the deterministic train/validation split.");
  }
};

/// A candidate pair of complete observations and its measured overlap.
struct CandidatePair {
  std::uint32_t a = 0, b = 0;
  double centroid_distance = 0.0;
  double jaccard = 0.0;
};

/// Every pair of complete (last) observations of the same sequence within the centroid
/// distance and time gap, with its exact convex-hull Jaccard index. Sorted by (a, b).
std::vector<CandidatePair> candidate_pairs(const dataset::SegmentDataset& data, const CorrespondenceConfig& cfg);

/// Fills data.correspondences from the candidates (Jaccard >= min_jaccard), with a split.
void select_correspondences(dataset::SegmentDataset& data, const std::vector<CandidatePair>& candidates,
                            const CorrespondenceConfig& cfg, const ClassConfig& classes);

/// Sets class_id, num_classes and the observation split: one class per track, tracks joined
/// by merge events and correspondences; the completeness and class-size filters.
void assign_classes(dataset::SegmentDataset& data, const ClassConfig& cfg);

/// Precision and recall of the Jaccard criterion against true instance identity (simulated
/// data), at one threshold: a candidate is truly the same object when both complete
/// observations have the same non-zero majority instance.
struct GroundTruthQuality {
  double threshold = 0.0;
  std::size_t accepted = 0, true_positives = 0, same_instance_candidates = 0;
  double precision() const { return accepted ? double(true_positives) / double(accepted) : 0.0; }
  double recall() const {
    return same_instance_candidates ? double(true_positives) / double(same_instance_candidates) : 0.0;
  }
};
std::vector<GroundTruthQuality> ground_truth_quality(const dataset::SegmentDataset& data,
                                                     const std::vector<CandidatePair>& candidates,
                                                     const std::vector<double>& thresholds);

/// Per-sequence counts.
struct SequenceStats {
  std::string name;
  std::size_t tracks = 0, observations = 0, classes = 0, correspondences = 0;
};
std::vector<SequenceStats> sequence_stats(const dataset::SegmentDataset& data);

}  // namespace segmap::tools
