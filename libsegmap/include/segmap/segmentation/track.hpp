#pragma once
// Segment tracks: the history s_1..s_n of one segment as it grows.

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "segmap/common/types.hpp"
#include "segmap/segmentation/segment_set.hpp"

namespace segmap::segmentation {

/// One observation: the segment as it was after scan `frame`.
struct Observation {
  std::size_t frame = 0;        ///< frame index of the scan (as passed to process())
  std::size_t scan_index = 0;   ///< 0-based count of scans processed before it
  double time = 0.0;            ///< seconds
  Pose robot_pose = Pose::Identity();  ///< T_w_velo of that scan
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  ///< world frame
  /// One point per active voxel of the segment (the mean of its points), world frame.
  std::vector<Eigen::Vector3f> points;
  /// Majority label of each of those voxels (same order); empty when no labels were given.
  std::vector<PointLabel> labels;
};

enum class TrackEnd : std::uint8_t {
  kLeftMap = 0,  ///< part of the segment left the local map's radius (it was then removed)
  kMerged = 1,   ///< merged into another track (see merged_into and the merge event)
  kFlushed = 2,  ///< still in the map when the sequence ended (SegmentationPipeline::flush)
  kStoppedGrowing = 3,  ///< did not grow for tracks.complete_after_scans scans (it stays in the map)
};
const char* track_end_name(TrackEnd e);

/// A completed track. Only tracks with at least one observation are reported.
struct Track {
  SegmentId id = 0;
  std::vector<Observation> observations;  ///< s_1..s_n, each larger by the growth ratio
  TrackEnd end = TrackEnd::kLeftMap;
  SegmentId merged_into = 0;  ///< when end == kMerged
  std::size_t completed_frame = 0;
  /// Voxels of the segment when the track ended (may exceed the largest observation).
  std::size_t final_size = 0;
  /// The segment grew beyond the reporting maximum at some point (no observation then).
  bool exceeded_max_size = false;
};

}  // namespace segmap::segmentation
