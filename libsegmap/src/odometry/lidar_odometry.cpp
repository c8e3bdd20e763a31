#include "segmap/odometry/lidar_odometry.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <thread>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "segmap/common/error.hpp"
#include "segmap/common/pose_math.hpp"
#include "segmap/common/timing.hpp"
#include "segmap/config/fields.hpp"
#include "segmap/io/scan_deskew.hpp"

namespace segmap::odometry {

namespace {

using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;

int thread_count(int threads) {
  if (threads > 0) return threads;
  const unsigned h = std::thread::hardware_concurrency();
  return h == 0 ? 1 : static_cast<int>(h);
}

/// Runs f(chunk) for chunk in [0, chunks) on `threads` threads. Which thread runs a chunk varies; what a
/// chunk computes does not, so results combined in chunk order are deterministic.
template <class F>
void for_chunks(std::size_t chunks, int threads, F&& f) {
  const std::size_t n = std::min<std::size_t>(static_cast<std::size_t>(std::max(threads, 1)), chunks);
  if (n <= 1) {
    for (std::size_t c = 0; c < chunks; ++c) f(c);
    return;
  }
  std::atomic<std::size_t> next{0};
  const auto work = [&] {
    for (std::size_t c; (c = next.fetch_add(1)) < chunks;) f(c);
  };
  std::vector<std::thread> pool;
  pool.reserve(n - 1);
  for (std::size_t i = 1; i < n; ++i) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();
}

constexpr std::size_t kChunk = 512;

/// How far a motion moves a point at `range` (KISS-ICP's model error): its translation plus the chord the
/// rotation sweeps at that range.
double motion_extent(const Pose& motion, double range) {
  return motion.translation().norm() + 2.0 * range * std::sin(0.5 * Eigen::AngleAxisd(motion.rotation()).angle());
}

}  // namespace

const char* odometry_status_name(OdometryStatus s) {
  switch (s) {
    case OdometryStatus::kRegistered: return "registered";
    case OdometryStatus::kTooFewPoints: return "too_few_points";
    case OdometryStatus::kNotConverged: return "not_converged";
    case OdometryStatus::kDegenerate: return "degenerate";
    case OdometryStatus::kFirst: return "first";
  }
  return "?";
}

std::string OdometryStats::yaml() const {
  char buf[512];
  std::snprintf(buf, sizeof(buf),
                "odometry: {scans: %zu, registered: %zu, too_few_points: %zu, not_converged: %zu, degenerate: %zu, "
                "deskew_retries: %zu, mean_iterations: %.2f, min_condition: %.4g}\n",
                scans, registered, too_few_points, not_converged, degenerate, deskew_retries,
                registered + degenerate > 0 ? double(iterations) / double(registered + degenerate) : 0.0,
                min_condition);
  return buf;
}

std::vector<Eigen::Vector3d> voxel_downsample(const std::vector<Eigen::Vector3d>& points, double voxel_m) {
  // Sized for a voxel per two points at a load of 1/2: no rehashing on the way.
  std::size_t slots = std::size_t{1} << 10;
  while (slots < points.size()) slots <<= 1;
  mapping::VoxelHashIndex seen(slots);
  std::vector<Eigen::Vector3d> out;
  out.reserve(points.size() / 4);
  const double inv = 1.0 / voxel_m;
  for (const Eigen::Vector3d& p : points) {
    bool inserted = false;
    seen.find_or_insert(voxel_coordinate(p.x(), inv), voxel_coordinate(p.y(), inv), voxel_coordinate(p.z(), inv), 0,
                        inserted);
    if (inserted) out.push_back(p);
  }
  return out;
}

IcpResult register_scan(const std::vector<Eigen::Vector3d>& source, const VoxelPointMap& map, const Pose& initial,
                        double max_distance_m, double kernel_m, int max_iterations, double convergence, int threads,
                        bool point_to_plane, double degenerate_below) {
  IcpResult res;
  res.pose = initial;
  const std::size_t chunks = (source.size() + kChunk - 1) / kChunk;
  struct Partial {
    Mat6 H;
    Vec6 g;
    Eigen::Matrix3d info;
    std::size_t n, planes;
  };
  std::vector<Partial> part(chunks);
  const int nthreads = thread_count(threads);
  const double k2 = kernel_m * kernel_m;
  Vec6 previous = Vec6::Zero();
  for (int it = 0; it < max_iterations; ++it) {
    const Eigen::Matrix3d R = res.pose.linear();
    const Eigen::Vector3d t = res.pose.translation();
    for_chunks(chunks, nthreads, [&](std::size_t c) {
      Partial& P = part[c];
      P.H.setZero();
      P.g.setZero();
      P.info.setZero();
      P.n = P.planes = 0;
      const std::size_t end = std::min(source.size(), (c + 1) * kChunk);
      for (std::size_t i = c * kChunk; i < end; ++i) {
        const Eigen::Vector3d p = R * source[i] + t;
        Eigen::Vector3d q, nrm;
        double d2;
        std::uint32_t slot = 0;
        if (!map.nearest(p, max_distance_m, q, d2, &slot)) continue;
        Eigen::Matrix<double, 3, 6> J;
        J.leftCols<3>().setIdentity();
        J.rightCols<3>() << 0, p.z(), -p.y(), -p.z(), 0, p.x(), p.y(), -p.x(), 0;  // -[p]x
        const bool plane = map.normal(slot, nrm);
        if (plane) {
          P.info.noalias() += nrm * nrm.transpose();
          ++P.planes;
        }
        // Geman-McClure: weight = k^2 / (k + e^2)^2 in the squared kernel scale k.
        if (point_to_plane && plane) {
          const double e = nrm.dot(p - q);
          const double s = k2 + e * e, w = k2 * k2 / (s * s);
          const Eigen::Matrix<double, 1, 6> Jn = nrm.transpose() * J;
          P.H.noalias() += w * Jn.transpose() * Jn;
          P.g.noalias() += (w * e) * Jn.transpose();
        } else if (point_to_plane) {
          continue;  // no surface to measure the distance to: its residual would pull towards no motion
        } else {
          const double s = k2 + d2, w = k2 * k2 / (s * s);
          P.H.noalias() += w * J.transpose() * J;
          P.g.noalias() += w * J.transpose() * (p - q);
        }
        ++P.n;
      }
    });
    Mat6 H = Mat6::Zero();
    Vec6 g = Vec6::Zero();
    res.surface_information.setZero();
    std::size_t n = 0, planes = 0;
    for (const Partial& P : part) H += P.H, g += P.g, n += P.n, planes += P.planes, res.surface_information += P.info;
    res.iterations = it + 1;
    res.correspondences = n;
    res.plane_correspondences = planes;
    if (n < 6) return res;  // not converged: too little to fix six degrees of freedom
    // A little damping (1e-3 of the mean curvature of translation and of rotation, each): a direction
    // the surfaces do not fix (along a flat corridor) then gets almost no update instead of an unbounded
    // one, and the iteration converges.
    const double lt = 1e-3 * H.topLeftCorner<3, 3>().trace() / 3.0, lr = 1e-3 * H.bottomRightCorner<3, 3>().trace() / 3.0;
    H.diagonal().head<3>().array() += lt;
    H.diagonal().tail<3>().array() += lr;
    Vec6 dx = -H.ldlt().solve(g);
    if (!dx.allFinite()) return res;
    // Solution remapping (Zhang et al., ICRA 2016): no update along the directions of translation
    // that the matched surfaces do not fix; the estimate keeps its initial value there.
    res.weak_directions = 0;
    if (degenerate_below > 0) {
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(res.surface_information);
      const Eigen::Vector3d ev = es.eigenvalues();
      for (int k = 0; k < 3; ++k) {
        if (ev(2) > 0 && ev(k) >= degenerate_below * ev(2)) continue;
        const Eigen::Vector3d u = es.eigenvectors().col(k);
        dx.head<3>() -= u * u.dot(dx.head<3>());
        ++res.weak_directions;
      }
      res.condition = ev(2) > 0 ? std::max(0.0, ev(0)) / ev(2) : 0.0;
    }
    res.pose = se3_exp(dx) * res.pose;
    res.last_update = dx.norm();
    if (dx.norm() < convergence) {
      res.converged = true;
      return res;
    }
    // A correspondence that comes and goes makes two poses alternate (each update undoes the last):
    // converged, at their midpoint.
    if (it > 0 && (dx + previous).norm() < convergence) {
      res.pose = se3_exp(-0.5 * dx) * res.pose;
      res.converged = true;
      return res;
    }
    previous = dx;
  }
  return res;
}

LidarOdometry::LidarOdometry(const LidarOdometryConfig& config, const Pose& initial_pose)
    : config_(config), map_(config.voxel_size_m, config.max_points_per_voxel), initial_(initial_pose) {
  config::validate(config_);  // ranges and relations (min_range_m below max_range_m)
  if (!initial_pose.matrix().allFinite()) throw ConfigError("odometry: the initial pose is not finite");
}

double LidarOdometry::threshold() const {
  if (config_.fixed_threshold_m > 0) return config_.fixed_threshold_m;
  if (model_samples_ == 0) return config_.initial_threshold_m;
  return std::sqrt(model_sse_ / double(model_samples_));
}

OdometryResult LidarOdometry::process(const PointCloud& points, double time_s, const std::vector<float>* times,
                                      PointCloud* deskewed) {
  if (!std::isfinite(time_s)) throw InputError("odometry: scan time is not finite");
  if (!times_.empty() && !(time_s > times_.back()))
    throw InputError("odometry: scan time " + std::to_string(time_s) + " s does not follow the previous scan's " +
                     std::to_string(times_.back()) + " s (times must increase)");
  if (times && times->size() != points.size())
    throw InputError("odometry: " + std::to_string(times->size()) + " point times for " +
                     std::to_string(points.size()) + " points");
  OdometryResult res;
  res.input_points = points.size();
  const bool first = poses_.empty();
  const double dt = first ? 0.0 : time_s - times_.back();
  const Pose prediction = first ? initial_ : Pose(poses_.back() * se3_exp(velocity_ * dt));

  // Vertical-angle correction, then per try: de-skewing with a motion over the revolution (first the
  // prediction's), range filter and downsampling.
  auto t0 = Clock::now();
  PointCloud corrected = points;
  if (config_.vertical_correction_deg != 0.0) {
    const double th = config_.vertical_correction_deg * M_PI / 180.0, c = std::cos(th), s = std::sin(th);
    for (PointXYZI& p : corrected) {
      const double x = p.x, y = p.y, z = p.z, rho = std::sqrt(x * x + y * y);
      if (rho < 1e-9) continue;
      p.x = static_cast<float>(x * c - s * x * z / rho);
      p.y = static_cast<float>(y * c - s * y * z / rho);
      p.z = static_cast<float>(z * c + s * rho);
    }
  }
  const bool deskew = config_.deskew && !first;
  std::vector<float> azimuth_times;
  if (deskew && !times) azimuth_times = io::revolution_times_from_azimuth(corrected);
  const std::vector<float>& point_times = times ? *times : azimuth_times;
  PointCloud scan;
  std::vector<Eigen::Vector3d> dense, source;
  const auto prepare = [&](const Vec6& velocity) {
    auto t = Clock::now();
    scan = corrected;
    if (deskew) io::deskew_scan(scan, point_times, se3_exp(velocity * config_.revolution_s));
    res.deskew_ms += ms_since(t);
    t = Clock::now();
    std::vector<Eigen::Vector3d> frame;
    frame.reserve(scan.size());
    const double r2lo = config_.min_range_m * config_.min_range_m, r2hi = config_.max_range_m * config_.max_range_m;
    for (const PointXYZI& p : scan) {
      const Eigen::Vector3d v(p.x, p.y, p.z);
      const double r2 = v.squaredNorm();
      if (v.allFinite() && r2 >= r2lo && r2 <= r2hi) frame.push_back(v);
    }
    dense = voxel_downsample(frame, 0.5 * config_.voxel_size_m);
    source = voxel_downsample(dense, 1.5 * config_.voxel_size_m);
    res.downsample_ms += ms_since(t);
  };
  res.deskew_ms = ms_since(t0);
  prepare(velocity_);
  res.source_points = source.size();

  Pose pose = prediction;
  const double sigma = threshold();
  res.threshold_m = sigma;
  bool add_to_map = true;
  ++stats_.scans;
  if (source.size() < static_cast<std::size_t>(config_.min_points)) {
    res.status = OdometryStatus::kTooFewPoints;
    ++stats_.too_few_points;
    add_to_map = false;
  } else if (first || map_.num_points() == 0) {
    res.status = OdometryStatus::kFirst;
  } else {
    t0 = Clock::now();
    const double prepared_ms = res.deskew_ms + res.downsample_ms;
    IcpResult icp = register_scan(source, map_, prediction, 3.0 * sigma, sigma / 3.0, config_.max_iterations,
                                  config_.convergence, config_.threads, config_.metric == "point_to_plane",
                                  config_.degenerate_below);
    // When the registered motion differs from the predicted one that de-skewed the scan (braking, a turn
    // beginning), the scan is de-skewed again with the registered motion and registered again from there.
    Vec6 used = velocity_;
    for (int retry = 0; deskew && retry < config_.deskew_retries && icp.converged && icp.pose.matrix().allFinite();
         ++retry) {
      const Vec6 v = se3_log(poses_.back().inverse() * icp.pose) / dt;
      if (!v.allFinite() ||
          motion_extent(se3_exp((v - used) * config_.revolution_s), config_.max_range_m) < config_.deskew_retry_m)
        break;
      used = v;
      prepare(used);
      icp = register_scan(source, map_, icp.pose, 3.0 * sigma, sigma / 3.0, config_.max_iterations, config_.convergence,
                          config_.threads, config_.metric == "point_to_plane", config_.degenerate_below);
      ++res.deskew_retries;
    }
    stats_.deskew_retries += static_cast<std::size_t>(res.deskew_retries);
    res.iterations = icp.iterations;
    res.correspondences = icp.correspondences;
    if (!icp.converged || !icp.pose.matrix().allFinite()) {
      res.status = OdometryStatus::kNotConverged;
      ++stats_.not_converged;
      add_to_map = false;
    } else {
      pose = icp.pose;
      stats_.iterations += static_cast<std::size_t>(icp.iterations);
      res.status = OdometryStatus::kRegistered;
      res.condition = icp.condition;
      res.degenerate_directions = icp.weak_directions;
      if (icp.weak_directions > 0) {
        res.status = OdometryStatus::kDegenerate;
        ++stats_.degenerate;
      }
      stats_.min_condition = std::min(stats_.min_condition, res.condition);
      if (res.status == OdometryStatus::kRegistered) ++stats_.registered;
      // The adaptive threshold: how far registrations move from the prediction.
      const double err = motion_extent(prediction.inverse() * pose, config_.max_range_m);
      if (err > config_.min_motion_m) {
        model_sse_ += err * err;
        ++model_samples_;
      }
    }
    res.icp_ms = ms_since(t0) - (res.deskew_ms + res.downsample_ms - prepared_ms);  // retries' preparation apart
  }
  if (deskewed) *deskewed = scan;

  t0 = Clock::now();
  if (!pose.matrix().allFinite()) pose = prediction;  // never a non-finite pose
  if (!first && res.status != OdometryStatus::kTooFewPoints && res.status != OdometryStatus::kNotConverged) {
    const Vec6 v = se3_log(poses_.back().inverse() * pose) / dt;
    if (v.allFinite()) velocity_ = v;
  }
  if (add_to_map) {
    std::vector<Eigen::Vector3d> world(dense.size());
    for (std::size_t i = 0; i < dense.size(); ++i) world[i] = pose * dense[i];
    const std::size_t before = map_.num_points();
    map_.add(world);
    res.map_points_added = map_.num_points() - before;
    map_.remove_far(pose.translation(), config_.max_range_m);
  }
  res.map_ms = ms_since(t0);
  res.pose = pose;
  poses_.push_back(pose);
  times_.push_back(time_s);
  return res;
}

}  // namespace segmap::odometry
