#include "segmap/recognition/centroid_index.hpp"

#include <cmath>

// nanoflann 1.4.3's dynamic index copies trees whose bounding box is filled lazily; GCC 12
// flags that copy (a false positive inside nanoflann).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <nanoflann.hpp>

namespace segmap::recognition {

namespace {
struct Cloud {
  const std::vector<Eigen::Vector3f>* pts = nullptr;
  std::size_t kdtree_get_point_count() const { return pts->size(); }
  float kdtree_get_pt(std::size_t i, std::size_t d) const { return (*pts)[i][static_cast<Eigen::Index>(d)]; }
  template <class BBox>
  bool kdtree_get_bbox(BBox&) const {
    return false;
  }
};
using Tree = nanoflann::KDTreeSingleIndexDynamicAdaptor<nanoflann::L2_Simple_Adaptor<float, Cloud>, Cloud, 3,
                                                        std::uint32_t>;
}  // namespace

struct CentroidIndex::Impl {
  Cloud cloud;
  Tree tree;
  explicit Impl(const std::vector<Eigen::Vector3f>* pts)
      : cloud{pts}, tree(3, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(10)) {}
};

CentroidIndex::CentroidIndex() : impl_(std::make_unique<Impl>(&points_)) {}
CentroidIndex::~CentroidIndex() = default;
CentroidIndex::CentroidIndex(CentroidIndex&& o) noexcept
    : points_(std::move(o.points_)), alive_(std::move(o.alive_)), live_(o.live_), impl_(std::move(o.impl_)) {
  if (impl_) impl_->cloud.pts = &points_;
}
CentroidIndex& CentroidIndex::operator=(CentroidIndex&& o) noexcept {
  points_ = std::move(o.points_);
  alive_ = std::move(o.alive_);
  live_ = o.live_;
  impl_ = std::move(o.impl_);
  if (impl_) impl_->cloud.pts = &points_;
  return *this;
}

std::uint32_t CentroidIndex::add(const Eigen::Vector3d& p) {
  const auto id = static_cast<std::uint32_t>(points_.size());
  points_.push_back(p.cast<float>());
  alive_.push_back(1);
  ++live_;
  impl_->tree.addPoints(id, id);
  return id;
}

void CentroidIndex::remove(std::uint32_t id) {
  if (id >= alive_.size() || !alive_[id]) return;
  alive_[id] = 0;
  --live_;
  impl_->tree.removePoint(id);
}

std::vector<std::uint32_t> CentroidIndex::radius(const Eigen::Vector3d& q, double r) const {
  std::vector<std::uint32_t> out;
  if (live_ == 0) return out;
  std::vector<std::pair<std::uint32_t, float>> hits;
  nanoflann::RadiusResultSet<float, std::uint32_t> rs(static_cast<float>(r * r), hits);
  const Eigen::Vector3f qf = q.cast<float>();
  impl_->tree.findNeighbors(rs, qf.data(), nanoflann::SearchParams());
  out.reserve(hits.size());
  for (const auto& h : hits)
    if (alive_[h.first]) out.push_back(h.first);
  return out;
}

bool CentroidIndex::nearest(const Eigen::Vector3d& q, std::uint32_t& id, double& distance) const {
  if (live_ == 0) return false;
  nanoflann::KNNResultSet<float, std::uint32_t> rs(1);
  std::uint32_t idx = 0;
  float d2 = 0;
  rs.init(&idx, &d2);
  const Eigen::Vector3f qf = q.cast<float>();
  impl_->tree.findNeighbors(rs, qf.data(), nanoflann::SearchParams());
  if (rs.size() == 0) return false;
  id = idx;
  distance = std::sqrt(d2);
  return true;
}

}  // namespace segmap::recognition
