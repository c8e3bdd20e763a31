#include "segmap/segmentation/euclidean_segmenter.hpp"

#include "segmap/config/fields.hpp"

namespace segmap::segmentation {

EuclideanSegmenter::EuclideanSegmenter(const EuclideanSegmenterConfig& config, double voxel_size_m)
    : IncrementalSegmenter((config::validate(config), config.growing_radius_m), voxel_size_m, true) {}

}  // namespace segmap::segmentation
