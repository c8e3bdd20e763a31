#include "segmap/recognition/icp.hpp"

#include <cmath>

#include <nanoflann.hpp>

#include "segmap/recognition/rigid_transform.hpp"

namespace segmap::recognition {

namespace {
struct Points {
  const std::vector<Eigen::Vector3f>* pts;
  std::size_t kdtree_get_point_count() const { return pts->size(); }
  float kdtree_get_pt(std::size_t i, std::size_t d) const { return (*pts)[i][static_cast<Eigen::Index>(d)]; }
  template <class BBox>
  bool kdtree_get_bbox(BBox&) const {
    return false;
  }
};
using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, Points>, Points, 3,
                                                 std::uint32_t>;
}  // namespace

IcpResult icp_point_to_point(const std::vector<Eigen::Vector3f>& source,
                             const std::vector<Eigen::Vector3f>& target, const Pose& initial,
                             const IcpConfig& config) {
  IcpResult r;
  r.T = initial;
  if (source.size() < 3 || target.size() < 3) return r;
  Points cloud{&target};
  Tree tree(3, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  tree.buildIndex();
  const double max_d2 = config.max_correspondence_m * config.max_correspondence_m;
  Point3List src, dst;
  for (int it = 0; it < config.max_iterations; ++it) {
    src.clear();
    dst.clear();
    double sum2 = 0;
    for (const Eigen::Vector3f& p : source) {
      const Eigen::Vector3d q = r.T * p.cast<double>();
      const Eigen::Vector3f qf = q.cast<float>();
      std::uint32_t idx = 0;
      float d2 = 0;
      nanoflann::KNNResultSet<float, std::uint32_t> rs(1);
      rs.init(&idx, &d2);
      tree.findNeighbors(rs, qf.data(), nanoflann::SearchParams());
      if (d2 > max_d2) continue;
      src.push_back(p.cast<double>());
      dst.push_back(target[idx].cast<double>());
      sum2 += d2;
    }
    r.iterations = it + 1;
    r.inliers = src.size();
    r.rms_m = src.empty() ? 0.0 : std::sqrt(sum2 / static_cast<double>(src.size()));
    if (src.size() < 3) return r;
    const Pose next = estimate_rigid_transform(src, dst);
    // Largest displacement of a source point between iterations (bounded via the centroid).
    const Pose delta = next * r.T.inverse();
    double move = delta.translation().norm();
    for (std::size_t i = 0; i < std::min<std::size_t>(src.size(), 64); ++i)
      move = std::max(move, (next * src[i] - r.T * src[i]).norm());
    r.T = next;
    if (move < config.convergence_m) {
      r.converged = true;
      break;
    }
  }
  return r;
}

}  // namespace segmap::recognition
