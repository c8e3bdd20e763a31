#include "segmap/segmentation/incremental_segmenter.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace segmap::segmentation {

using mapping::kNoSegment;
using mapping::kNoVoxel;
using mapping::VoxelId;
using mapping::VoxelKey;

namespace {
// Marks a new voxel already queued in this scan's growth (never a real id in practice:
// ids would need 4 billion segments).
constexpr SegmentId kQueued = std::numeric_limits<SegmentId>::max();
}  // namespace

std::vector<VoxelKey> offsets_within(double radius_m, double voxel_size_m) {
  const double r = radius_m / voxel_size_m;
  const int k = static_cast<int>(std::floor(r + 1e-9));
  const double r2 = r * r * (1.0 + 1e-9);
  std::vector<VoxelKey> out;
  for (int dx = -k; dx <= k; ++dx)
    for (int dy = -k; dy <= k; ++dy)
      for (int dz = -k; dz <= k; ++dz) {
        if (dx == 0 && dy == 0 && dz == 0) continue;
        if (dx * dx + dy * dy + dz * dz <= r2) out.push_back({dx, dy, dz});
      }
  // nearest first: the common case (a direct neighbour) is found early
  std::stable_sort(out.begin(), out.end(), [](const VoxelKey& a, const VoxelKey& b) {
    return a.x * a.x + a.y * a.y + a.z * a.z < b.x * b.x + b.y * b.y + b.z * b.z;
  });
  return out;
}

IncrementalSegmenter::IncrementalSegmenter(double growing_radius_m, double voxel_size_m, bool trivial_predicates)
    : radius_(growing_radius_m),
      trivial_(trivial_predicates),
      offsets_(offsets_within(growing_radius_m, voxel_size_m)) {}

void IncrementalSegmenter::update(mapping::LocalMap& map, const std::vector<VoxelId>& newly_active,
                                  SegmentSet& segments, std::size_t frame, std::vector<MergeEvent>& merges) {
  prepare(map, newly_active);
  for (VoxelId seed : newly_active) {
    {
      const mapping::Voxel& s = map.voxel(seed);
      if (!s.alive || !s.active || s.segment != kNoSegment || (!trivial_ && !segmentable(s))) continue;
    }
    // Grow over the new, unassigned voxels reachable from the seed, collecting the
    // existing segments they touch.
    queue_.clear();
    component_.clear();
    touched_.clear();
    map.voxel(seed).segment = kQueued;
    queue_.push_back(seed);
    while (!queue_.empty()) {
      const VoxelId u = queue_.back();
      queue_.pop_back();
      component_.push_back(u);
      const VoxelKey ku = map.voxel(u).key;
      map.for_each_at_offsets(ku, offsets_, [&](VoxelId w) {
        mapping::Voxel& vw = map.voxel(w);
        if (!vw.active || vw.segment == kQueued) return;
        if (!trivial_ && (!segmentable(vw) || !connected(map.voxel(u), vw))) return;
        if (vw.segment == kNoSegment) {
          vw.segment = kQueued;
          queue_.push_back(w);
        } else if (std::find(touched_.begin(), touched_.end(), vw.segment) == touched_.end()) {
          touched_.push_back(vw.segment);
        }
      });
    }
    SegmentId target;
    if (touched_.empty())
      target = segments.create(frame);
    else if (touched_.size() == 1)
      target = touched_.front();
    else
      target = segments.merge(touched_, map, frame, merges);
    for (VoxelId u : component_) {
      map.voxel(u).segment = kNoSegment;
      segments.add(target, u, map, frame);
    }
  }
}

}  // namespace segmap::segmentation
