#pragma once
// Incremental Euclidean segmentation: every active voxel is segmentable and neighbours
// within the growing radius always connect. Meant to run on the map without the ground,
// which then separates the objects.

#include "segmap/segmentation/incremental_segmenter.hpp"

namespace segmap::segmentation {

struct EuclideanSegmenterConfig {
  double growing_radius_m = 0.2;

  template <class V>
  void visit(V& v) {
    v.field("growing_radius_m", growing_radius_m,
            "Two active voxels whose centres are within this distance are in the same segment [m].",
            {0.01, 5.0});
  }
};

class EuclideanSegmenter final : public IncrementalSegmenter {
 public:
  EuclideanSegmenter(const EuclideanSegmenterConfig& config, double voxel_size_m);
  bool segmentable(const mapping::Voxel&) const override { return true; }
  bool connected(const mapping::Voxel&, const mapping::Voxel&) const override { return true; }
};

}  // namespace segmap::segmentation
