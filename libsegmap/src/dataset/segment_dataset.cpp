#include "segmap/dataset/segment_dataset.hpp"

#include <map>
#include <utility>

namespace segmap::dataset {

std::vector<Eigen::Vector3f> SegmentObservation::world_points() const {
  std::vector<Eigen::Vector3f> out(points.size());
  const Eigen::Matrix3f R = T_world_local.linear().cast<float>();
  const Eigen::Vector3d t = T_world_local.translation();
  for (std::size_t i = 0; i < points.size(); ++i)
    out[i] = ((R * points[i]).cast<double>() + t).cast<float>();
  return out;
}

std::vector<std::uint32_t> SegmentDataset::last_observation_of_each() const {
  // Largest scan index per (sequence, track); ties resolved by the later entry.
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> last;
  for (std::uint32_t i = 0; i < observations.size(); ++i) {
    const auto& o = observations[i];
    auto [it, inserted] = last.emplace(std::make_pair(o.sequence, o.track), i);
    if (!inserted && observations[it->second].scan <= o.scan) it->second = i;
  }
  std::vector<std::uint32_t> out;
  out.reserve(last.size());
  for (const auto& kv : last) out.push_back(kv.second);
  return out;
}

}  // namespace segmap::dataset
