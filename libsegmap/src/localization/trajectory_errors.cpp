#include "segmap/localization/trajectory_errors.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "segmap/common/error.hpp"

namespace segmap::localization {

namespace {
double rotation_angle(const Eigen::Matrix3d& R) {
  const double c = std::clamp(0.5 * (R.trace() - 1.0), -1.0, 1.0);
  return std::acos(c);
}
}  // namespace

KittiErrors kitti_errors(const PoseList& gt, const PoseList& est, std::vector<double> lengths,
                         std::size_t step) {
  if (gt.size() != est.size())
    throw InputError("kitti_errors: " + std::to_string(gt.size()) + " ground-truth poses but " +
                     std::to_string(est.size()) + " estimated");
  if (lengths.empty()) lengths = {100, 200, 300, 400, 500, 600, 700, 800};
  step = std::max<std::size_t>(1, step);
  KittiErrors out;
  out.lengths_m = lengths;
  out.translation_percent_by_length.assign(lengths.size(), 0.0);
  out.rotation_deg_per_m_by_length.assign(lengths.size(), 0.0);
  out.segments_by_length.assign(lengths.size(), 0);
  const std::size_t n = gt.size();
  std::vector<double> dist(n, 0.0);
  for (std::size_t i = 1; i < n; ++i) dist[i] = dist[i - 1] + (gt[i].translation() - gt[i - 1].translation()).norm();

  double sum_t = 0, sum_r = 0;
  for (std::size_t first = 0; first < n; first += step) {
    for (std::size_t li = 0; li < lengths.size(); ++li) {
      const double len = lengths[li];
      // First frame whose travelled distance from `first` reaches len.
      const auto it = std::lower_bound(dist.begin() + static_cast<std::ptrdiff_t>(first), dist.end(), dist[first] + len);
      if (it == dist.end()) continue;
      const std::size_t last = static_cast<std::size_t>(it - dist.begin());
      const Pose d_gt = gt[first].inverse() * gt[last];
      const Pose d_est = est[first].inverse() * est[last];
      const Pose err = d_est.inverse() * d_gt;
      const double te = err.translation().norm() / len;
      const double re = rotation_angle(err.rotation()) / len;
      sum_t += te;
      sum_r += re;
      ++out.segments;
      out.translation_percent_by_length[li] += te;
      out.rotation_deg_per_m_by_length[li] += re;
      ++out.segments_by_length[li];
    }
  }
  constexpr double kDeg = 180.0 / M_PI;
  if (out.segments) {
    out.translation_percent = 100.0 * sum_t / static_cast<double>(out.segments);
    out.rotation_deg_per_m = kDeg * sum_r / static_cast<double>(out.segments);
  }
  for (std::size_t li = 0; li < lengths.size(); ++li) {
    const auto c = static_cast<double>(out.segments_by_length[li]);
    if (c > 0) {
      out.translation_percent_by_length[li] *= 100.0 / c;
      out.rotation_deg_per_m_by_length[li] *= kDeg / c;
    }
  }
  return out;
}

std::vector<double> position_errors(const PoseList& gt, const PoseList& est) {
  if (gt.size() != est.size())
    throw InputError("position_errors: " + std::to_string(gt.size()) + " ground-truth poses but " +
                     std::to_string(est.size()) + " estimated");
  std::vector<double> e(gt.size());
  for (std::size_t i = 0; i < gt.size(); ++i) e[i] = (gt[i].translation() - est[i].translation()).norm();
  return e;
}

}  // namespace segmap::localization
