#include "segmap/segmentation/segment_set.hpp"

#include <algorithm>

namespace segmap::segmentation {

SegmentId SegmentSet::create(std::size_t frame) {
  const SegmentId id = next_id_++;
  Segment& s = segments_[id];
  s.id = id;
  s.created_frame = frame;
  s.last_grown_frame = frame;
  return id;
}

void SegmentSet::add(SegmentId id, mapping::VoxelId v, mapping::LocalMap& map, std::size_t frame) {
  Segment& s = segments_.at(id);
  s.voxels.push_back(v);
  s.last_grown_frame = frame;
  map.voxel(v).segment = id;
}

SegmentId SegmentSet::merge(const std::vector<SegmentId>& ids, mapping::LocalMap& map, std::size_t frame,
                            std::vector<MergeEvent>& events) {
  const SegmentId into = *std::min_element(ids.begin(), ids.end());
  Segment& target = segments_.at(into);
  for (SegmentId from : ids) {
    if (from == into) continue;
    auto it = segments_.find(from);
    if (it == segments_.end()) continue;  // listed twice
    for (mapping::VoxelId v : it->second.voxels) map.voxel(v).segment = into;
    if (it->second.voxels.size() > target.voxels.size()) target.voxels.swap(it->second.voxels);
    target.voxels.insert(target.voxels.end(), it->second.voxels.begin(), it->second.voxels.end());
    target.created_frame = std::min(target.created_frame, it->second.created_frame);
    segments_.erase(it);
    events.push_back({frame, from, into});
  }
  target.last_grown_frame = frame;
  return into;
}

void SegmentSet::remove_with_voxels(SegmentId id, mapping::LocalMap& map) {
  auto it = segments_.find(id);
  if (it == segments_.end()) return;
  for (mapping::VoxelId v : it->second.voxels) map.remove(v);
  segments_.erase(it);
}

}  // namespace segmap::segmentation
