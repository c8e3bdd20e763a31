#pragma once
// segmap-localize's CSV helpers shared by its modes.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "segmap/app/cli.hpp"
#include "segmap/common/pose_math.hpp"
#include "segmap/common/types.hpp"
#include "segmap/localization/localizer.hpp"
#include "segmap/recognition/segment_map.hpp"

namespace segmap::app {

/// `x,y,z,qx,qy,qz,qw` of a pose.
inline void pose_cols(std::ostringstream& os, const Pose& p) {
  const Eigen::Quaterniond q(p.rotation());
  char buf[256];
  std::snprintf(buf, sizeof(buf), "%.4f,%.4f,%.4f,%.6f,%.6f,%.6f,%.6f", p.translation().x(), p.translation().y(),
                p.translation().z(), q.x(), q.y(), q.z(), q.w());
  os << buf;
}

/// summary.yaml's `verification:` block; warns when the clique search's node budget stopped any
/// search (those verifications used the largest clique found by then, which may not be maximum).
inline std::string verification_yaml(const localization::VerificationStats& s) {
  if (s.budget_hits > 0)
    warn(std::to_string(s.budget_hits) + " of " + std::to_string(s.searches) +
         " clique searches hit the node budget (localizer.verification.max_clique_nodes); they used the largest "
         "clique found by then");
  return s.yaml();
}

/// summary.yaml's `map_descriptor_storage` line: how the map holds its descriptors and, int8,
/// how many values were clamped (a nonzero count says some descriptors are wrong beyond the bound);
/// and its `map_index` line: the retrieval index (map.index.type) and whether FAISS holds the map.
inline std::string descriptor_storage_yaml(const recognition::SegmentMap& map) {
  const recognition::ApproximateIndex& index = map.index();
  const recognition::DescriptorIndex& d = map.descriptors();
  std::ostringstream os;
  if (index.approximate()) {
    os << "map_descriptor_storage: {storage: faiss-ivf-" << index.faiss_codes()
       << ", bytes_per_descriptor: " << index.bytes_per_descriptor();
  } else {
    os << "map_descriptor_storage: {storage: " << (d.int8() ? "int8" : "float")
       << ", bytes_per_descriptor: " << d.bytes_per_descriptor();
    if (d.int8())
      os << ", quantised: " << (d.quantised() ? "true" : "false") << ", values_clamped: " << d.values_clamped()
         << ", refits: " << d.refits() << ", error_bound: " << (d.quantised() ? d.quantiser().error_bound() : 0.f);
  }
  os << "}\n";
  const std::size_t slots = std::max<std::size_t>(1, index.size());
  os << "map_index: {type: " << index.config().type << ", approximate: " << (index.approximate() ? "true" : "false")
     << ", exact_below: " << index.config().exact_below << ", nprobe: " << index.config().nprobe
     << ", slots: " << index.size() << ", removed: " << index.removed()
     << ", bytes_per_slot: " << double(index.memory_bytes()) / double(slots) << "}\n";
  return os.str();
}

}  // namespace segmap::app
