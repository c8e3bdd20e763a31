#pragma once
// Incremental region growing over the active voxels of the local map (Dube et al. 2018).
//
// Only the voxels that became active in the last scan seed the growth. Two active voxels
// are neighbours when their voxel centres are within the growing radius (a fixed set of
// grid offsets, so neighbourhoods never change once voxels exist) and the segmenter's
// `connected` predicate holds. Each connected group of new voxels joins the one existing
// segment it touches, forms a new segment when it touches none, or merges all the
// segments it touches into the smallest id. After every update the segments are exactly
// the connected components of that neighbour graph over the segmentable active voxels
// (the tests check this against a batch clustering).

#include <memory>
#include <string>
#include <vector>

#include "segmap/mapping/local_map.hpp"
#include "segmap/segmentation/segment_set.hpp"

namespace segmap::segmentation {

class IncrementalSegmenter {
 public:
  virtual ~IncrementalSegmenter() = default;

  /// Assigns the voxels that became active in scan `frame` to segments; merges append to `merges`.
  void update(mapping::LocalMap& map, const std::vector<mapping::VoxelId>& newly_active, SegmentSet& segments,
              std::size_t frame, std::vector<MergeEvent>& merges);

  /// Radius within which voxel centres are neighbours [m].
  double growing_radius_m() const { return radius_; }
  /// Grid offsets whose voxel centres are within the growing radius (without 0,0,0).
  const std::vector<mapping::VoxelKey>& neighbour_offsets() const { return offsets_; }

  /// Whether a voxel can belong to a segment at all.
  virtual bool segmentable(const mapping::Voxel& v) const = 0;
  /// Whether two segmentable neighbouring voxels belong to the same segment.
  virtual bool connected(const mapping::Voxel& a, const mapping::Voxel& b) const = 0;

 protected:
  /// `trivial_predicates`: segmentable() and connected() always hold (skips the calls).
  IncrementalSegmenter(double growing_radius_m, double voxel_size_m, bool trivial_predicates);
  /// Called before growing, once all voxels of the scan are in the map (e.g. normals).
  virtual void prepare(mapping::LocalMap& /*map*/, const std::vector<mapping::VoxelId>& /*newly_active*/) {}

 private:
  double radius_;
  bool trivial_;
  std::vector<mapping::VoxelKey> offsets_;
  // scratch buffers, kept to avoid reallocating every scan
  std::vector<mapping::VoxelId> queue_, component_;
  std::vector<SegmentId> touched_;
};

/// Grid offsets (in voxels) whose centres lie within `radius_m` of the origin voxel's centre.
std::vector<mapping::VoxelKey> offsets_within(double radius_m, double voxel_size_m);

}  // namespace segmap::segmentation
