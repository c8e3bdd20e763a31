#pragma once
// The segments of the local map: which active voxels belong together, under a stable id.
//
// Ids come from this instance (1, 2, 3, ...; 0 means "no segment"), never from a global
// counter. When segments merge, the merged segment keeps the smallest id and one
// MergeEvent is recorded per id that disappears.

#include <cstdint>
#include <unordered_map>
#include <vector>

#include "segmap/mapping/local_map.hpp"

namespace segmap::segmentation {

using SegmentId = std::uint32_t;

/// Segment (and track) `from` was merged into `into` while processing scan `frame`.
struct MergeEvent {
  std::size_t frame = 0;
  SegmentId from = 0, into = 0;
};

struct Segment {
  SegmentId id = 0;
  std::vector<mapping::VoxelId> voxels;
  std::size_t created_frame = 0;
  std::size_t last_grown_frame = 0;
};

class SegmentSet {
 public:
  /// A new empty segment with a fresh id.
  SegmentId create(std::size_t frame);
  /// Adds an active voxel that has no segment yet.
  void add(SegmentId id, mapping::VoxelId v, mapping::LocalMap& map, std::size_t frame);
  /// Merges every id of `ids` into the smallest one, relabels the voxels, appends one event
  /// per vanished id to `events` and returns the surviving id.
  SegmentId merge(const std::vector<SegmentId>& ids, mapping::LocalMap& map, std::size_t frame,
                  std::vector<MergeEvent>& events);
  /// Removes a segment and all its voxels from the map.
  void remove_with_voxels(SegmentId id, mapping::LocalMap& map);
  void clear() { segments_.clear(); }

  const Segment* find(SegmentId id) const {
    const auto it = segments_.find(id);
    return it == segments_.end() ? nullptr : &it->second;
  }
  const std::unordered_map<SegmentId, Segment>& all() const { return segments_; }
  std::size_t size() const { return segments_.size(); }
  /// The id the next created segment will get.
  SegmentId next_id() const { return next_id_; }

 private:
  std::unordered_map<SegmentId, Segment> segments_;
  SegmentId next_id_ = 1;
};

}  // namespace segmap::segmentation
