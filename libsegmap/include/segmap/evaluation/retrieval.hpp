#pragma once
// The paper's retrieval evaluation on a segment dataset (Section 5): which pairs are
// positives and negatives for the ROC, and how many neighbours a segment needs, as a
// function of its completeness, to retrieve the correct segment among the complete
// segments of the other visits.

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "segmap/common/descriptor_matrix.hpp"
#include "segmap/dataset/segment_dataset.hpp"

namespace segmap::evaluation {

struct RocPairConfig {
  std::size_t negatives_per_positive = 1000;  // paper: 1000
  std::size_t max_negatives = 50000000;       // cap on the total (memory, time): 0.8 GB of pairs
  double min_negative_distance_m = 20.0;      // negatives: centroids farther apart than this
  std::uint64_t seed = 0;
  template <class V>
  void visit(V& v) {
    v.field("negatives_per_positive", negatives_per_positive, "Negative pairs sampled per positive pair.",
            {1.0, 1e6});
    v.field("max_negatives", max_negatives,
            "At most this many negative pairs in all (drives with many revisits have hundreds of thousands of "
            "positives; 1000 negatives each would take gigabytes and most of the evaluation's time, for an AUC "
            "that 50 million already pins to about 1e-4).",
            {1.0, 1e10});
    v.field("min_negative_distance_m", min_negative_distance_m,
            "Negative pairs: observations whose centroids are farther apart than this [m].", {0.0, 1e6});
    v.field("seed", seed, "Seed of the negative sampling.");
  }
};

struct PairSet {
  std::vector<std::pair<std::uint32_t, std::uint32_t>> positives, negatives;
};

/// Positives: every pair of observations of two tracks joined by a correspondence.
/// Negatives: sampled uniformly among observation pairs farther apart than the distance,
/// negatives_per_positive per positive and at most max_negatives in all.
PairSet roc_pairs(const dataset::SegmentDataset& data, const RocPairConfig& cfg);

/// Completeness of every observation: its points / the points of its track's last observation.
std::vector<double> observation_completeness(const dataset::SegmentDataset& data);

/// L2 distance between the descriptors of each pair (`desc`: one column per observation of the dataset).
std::vector<double> pair_distances(const DescriptorMatrix& desc,
                                   const std::vector<std::pair<std::uint32_t, std::uint32_t>>& pairs);

/// One retrieval query: an observation of a track that has a corresponding track.
struct RetrievalQuery {
  std::uint32_t observation = 0;
  std::vector<std::uint32_t> targets;  ///< complete observations of the corresponding tracks
  double completeness = 0.0;           ///< points / points of the track's last observation
};

/// Queries for every observation of a track with a correspondence, and the database of
/// complete observations (the last of each track).
struct RetrievalSetup {
  std::vector<RetrievalQuery> queries;
  std::vector<std::uint32_t> database;
};
RetrievalSetup retrieval_setup(const dataset::SegmentDataset& data);

/// For each query: 1 + the number of database entries of other visits (complete observations
/// more than `min_time_gap_s` from the query's own track) that are closer in descriptor space
/// than the nearest correct target; the database size when that distance is not finite.
/// `desc`: one column per observation of the dataset. Distances through one GEMM per batch of queries.
std::vector<std::size_t> retrieval_ranks(const dataset::SegmentDataset& data, const DescriptorMatrix& desc,
                                         const RetrievalSetup& setup, double min_time_gap_s);

/// Squared L2 distances between every column of `a` (rows of the result) and every column of `b`
/// (its columns), as ||a||^2 + ||b||^2 - 2 a^T b.
Eigen::MatrixXf squared_distances(const DescriptorMatrix& a, const DescriptorMatrix& b);

/// Box-plot statistics of values (median, quartiles, 5/95 % whiskers).
struct BoxStats {
  std::size_t count = 0;
  double median = 0, q1 = 0, q3 = 0, p5 = 0, p95 = 0, mean = 0;
};
BoxStats box_stats(std::vector<double> values);

/// Ranks binned by completeness into `bins` equal bins over [0, 1] (1.0 in the last bin).
std::vector<BoxStats> ranks_by_completeness(const RetrievalSetup& setup, const std::vector<std::size_t>& ranks,
                                            std::size_t bins = 10);

}  // namespace segmap::evaluation
