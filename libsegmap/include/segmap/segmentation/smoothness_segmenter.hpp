#pragma once
// Incremental smoothness segmentation: region growing on normals and curvature, which
// extracts planar-like structure (walls, floors, facades) without removing the ground.
//
// When a voxel becomes active its normal and curvature are estimated once, by PCA of the
// means of the active voxels within `normal_radius_m` (those in the map at the end of
// that scan). A voxel is segmentable when it had at least `min_normal_neighbours`
// neighbours and its curvature lambda_min / (lambda_1 + lambda_2 + lambda_3) is at most
// `max_curvature`; two neighbouring segmentable voxels connect when their normals differ
// by at most `max_angle_deg` (unoriented).

#include "segmap/segmentation/incremental_segmenter.hpp"

namespace segmap::segmentation {

struct SmoothnessSegmenterConfig {
  double growing_radius_m = 0.2;
  double normal_radius_m = 0.3;
  int min_normal_neighbours = 6;
  double max_angle_deg = 10.0;
  double max_curvature = 0.05;

  template <class V>
  void visit(V& v) {
    v.field("growing_radius_m", growing_radius_m,
            "Voxels whose centres are within this distance are neighbours [m].", {0.01, 5.0});
    v.field("normal_radius_m", normal_radius_m,
            "Radius of the neighbourhood whose PCA gives a voxel's normal and curvature [m].", {0.05, 5.0});
    v.field("min_normal_neighbours", min_normal_neighbours,
            "Active voxels (itself included) needed in that radius for a usable normal.", {3, 1000});
    v.field("max_angle_deg", max_angle_deg, "Largest angle between the normals of connected voxels [deg].",
            {0.1, 90.0});
    v.field("max_curvature", max_curvature,
            "Largest curvature lambda_min/sum(lambda) of a segmentable voxel (0 plane, 1/3 isotropic).",
            {0.0, 0.34});
  }
};

class SmoothnessSegmenter final : public IncrementalSegmenter {
 public:
  SmoothnessSegmenter(const SmoothnessSegmenterConfig& config, double voxel_size_m);
  bool segmentable(const mapping::Voxel& v) const override { return v.curvature <= max_curvature_; }
  bool connected(const mapping::Voxel& a, const mapping::Voxel& b) const override {
    return std::abs(a.normal.dot(b.normal)) >= cos_max_angle_;
  }

 protected:
  void prepare(mapping::LocalMap& map, const std::vector<mapping::VoxelId>& newly_active) override;

 private:
  SmoothnessSegmenterConfig config_;
  std::vector<mapping::VoxelKey> normal_offsets_;
  float max_curvature_;
  float cos_max_angle_;
};

}  // namespace segmap::segmentation
