#include "segmap/sim/simulator.hpp"

#include <algorithm>
#include <thread>

#include "segmap/common/error.hpp"
#include "segmap/sim/odometry.hpp"
#include "segmap/sim/random.hpp"
#include "segmap/sim/ray_caster.hpp"
#include "segmap/sim/sensor.hpp"
#include "segmap/sim/traffic.hpp"

namespace segmap::sim {

std::uint64_t drive_seed(const SimConfig& cfg, const std::string& sequence) {
  std::uint64_t id = 0;
  const bool digits = !sequence.empty() && std::all_of(sequence.begin(), sequence.end(), [](char c) { return c >= '0' && c <= '9'; });
  if (digits && sequence.size() < 10) id = std::stoull(sequence);
  else
    for (char c : sequence) id = hash_combine(id, static_cast<unsigned char>(c));
  return hash_of(static_cast<std::uint64_t>(cfg.seed), 0xd21e, id + static_cast<std::uint64_t>(cfg.drive.variant));
}

io::Calibration kitti_calibration() {
  io::Calibration c;
  const double tr[12] = {4.276802385584e-04, -9.999672484946e-01, -8.084491683471e-03, -1.198459927713e-02,
                         -7.210626507497e-03, 8.081198471645e-03,  -9.999413164504e-01, -5.403984729748e-02,
                         9.999738645903e-01,  4.859485810390e-04,  -7.206933692422e-03, -2.921968648686e-01};
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 4; ++k) m(r, k) = tr[4 * r + k];
  // Re-orthonormalise the printed rotation so that Tr is an exact rigid transform.
  const Eigen::Matrix3d R = Eigen::Quaterniond(Eigen::Matrix3d(m.block<3, 3>(0, 0))).normalized().toRotationMatrix();
  c.Tr.linear() = R;
  c.Tr.translation() = m.block<3, 1>(0, 3);
  const double f = 7.188560e+02, cx = 6.071928e+02, cy = 1.852157e+02;
  const double tx[4] = {0.0, -3.861448e+02, 4.538225e+01, -3.372877e+02};
  const double ty[4] = {0.0, 0.0, -1.130887e-01, 2.369057e+00};
  const double tz[4] = {0.0, 0.0, 3.779761e-03, 4.915215e-03};
  std::array<Eigen::Matrix<double, 3, 4>, 4> P;
  for (int i = 0; i < 4; ++i) {
    P[static_cast<std::size_t>(i)] << f, 0, cx, tx[i], 0, f, cy, ty[i], 0, 0, 1, tz[i];
  }
  c.P = P;
  return c;
}

Simulator::Simulator(const SimConfig& cfg, const std::string& sequence) : cfg_(cfg) {
  check(cfg_);
  seed_ = drive_seed(cfg_, sequence);
  world_ = generate_world(cfg_.world, static_cast<std::uint64_t>(cfg_.seed));
  drive_ = plan_drive(world_, cfg_.drive, cfg_.sensor, seed_);
  traffic_ = std::make_unique<Traffic>(world_, cfg_.traffic, drive_, cfg_.sensor.max_range_m, seed_);
  caster_ = std::make_unique<RayCaster>();
  caster_->set_layer(0, world_.mesh);
  pattern_ = std::make_unique<ScanPattern>(cfg_.sensor);
  const std::size_t n = pattern_->size();
  wx_.resize(n);
  wy_.resize(n);
  wz_.resize(n);
  if (cfg_.sensor.motion_distortion) {
    ox_.resize(n);
    oy_.resize(n);
    oz_.resize(n);
    fire_R_.resize(static_cast<std::size_t>(pattern_->steps));
    fire_o_.resize(static_cast<std::size_t>(pattern_->steps));
  }
  range_.resize(n);
  intensity_.resize(n);
  label_.resize(n);
}

Simulator::~Simulator() = default;

std::size_t Simulator::num_scans() const {
  const std::size_t n = drive_.poses.size();
  return cfg_.output.max_scans > 0 ? std::min(n, static_cast<std::size_t>(cfg_.output.max_scans)) : n;
}

PoseList Simulator::odometry() const {
  PoseList truth(drive_.poses.begin(), drive_.poses.begin() + static_cast<std::ptrdiff_t>(num_scans()));
  return drift_odometry(truth, cfg_.odometry, seed_);
}

Pose Simulator::firing_pose(std::size_t k, double tau) const {
  if (k >= drive_.times.size()) throw Error("scan " + std::to_string(k) + " is beyond the drive");
  return drive_.pose_at(drive_.times[k] + (tau - 0.5) / cfg_.sensor.rate_hz);
}

Pose Simulator::revolution_motion(std::size_t k) const { return firing_pose(k, 0.0).inverse() * firing_pose(k, 1.0); }

RayHit Simulator::cast_ray(const Eigen::Vector3f& origin, const Eigen::Vector3f& dir, float tnear, float tfar) const {
  return caster_->cast_one(origin, dir, tnear, tfar);
}

const ObjectInfo& Simulator::object_of(unsigned layer, std::uint32_t prim) const {
  if (layer == 0) return world_.objects[world_.mesh.triangle_object[prim]];
  if (layer == 1) return parked_objects_[parked_mesh_.triangle_object[prim]];
  return moving_objects_[moving_mesh_.triangle_object[prim]];
}

void Simulator::update_scene(std::size_t k) {
  const double t = drive_.times[k];
  const std::size_t e = traffic_->epoch_of(t);
  if (e != epoch_) {
    parked_mesh_.clear();
    parked_objects_.clear();
    traffic_->parked_cars(e, parked_mesh_, parked_objects_);
    caster_->set_layer(1, parked_mesh_);
    epoch_ = e;
  }
  moving_mesh_.clear();
  moving_objects_.clear();
  traffic_->moving_cars(t, drive_.poses[k].translation(), cfg_.sensor.max_range_m, moving_mesh_, moving_objects_);
  caster_->set_layer(2, moving_mesh_);
  caster_->commit();
}

void Simulator::make_scan(std::size_t k, ScanData& out) {
  if (k >= drive_.poses.size()) throw Error("scan " + std::to_string(k) + " is beyond the drive");
  update_scene(k);
  const Pose& T = drive_.poses[k];
  const Eigen::Matrix3f R = T.linear().cast<float>();
  const Eigen::Vector3f o = T.translation().cast<float>();
  const ScanPattern& p = *pattern_;
  const auto& s = cfg_.sensor;
  const float tfar = static_cast<float>(s.max_range_m + 4 * s.range_noise_m + 0.1);
  const float tnear = static_cast<float>(std::max(0.0, s.min_range_m - 4 * s.range_noise_m - 0.1));
  const std::size_t beams = static_cast<std::size_t>(p.beams);

  const std::uint64_t key = frame_key(seed_, k);
  const bool distort = s.motion_distortion;

  // Each thread takes whole azimuth steps; every value depends only on (seed, frame, ray).
  auto work = [&](std::size_t a0, std::size_t a1) {
    enable_ftz_daz();
    if (distort)
      for (std::size_t a = a0; a < a1; ++a) {
        // The sensor pose when step a fires, along the drive.
        const Pose Ta = firing_pose(k, p.firing_tau[a]);
        fire_R_[a] = Ta.linear().cast<float>();
        fire_o_[a] = Ta.translation().cast<float>();
      }
    constexpr std::size_t kChunk = 1024;
    RayHit hits[kChunk];
    for (std::size_t r0 = a0 * beams; r0 < a1 * beams; r0 += kChunk) {
      const std::size_t m = std::min(kChunk, a1 * beams - r0);
      if (distort) {
        std::size_t a = r0 / beams, b = r0 % beams;
        for (std::size_t i = r0; i < r0 + m; ++i) {
          const Eigen::Vector3f d = fire_R_[a] * Eigen::Vector3f(p.x[i], p.y[i], p.z[i]);
          const Eigen::Vector3f& oa = fire_o_[a];
          wx_[i] = d.x();
          wy_[i] = d.y();
          wz_[i] = d.z();
          ox_[i] = oa.x();
          oy_[i] = oa.y();
          oz_[i] = oa.z();
          if (++b == beams) {
            b = 0;
            ++a;
          }
        }
        caster_->cast(&ox_[r0], &oy_[r0], &oz_[r0], &wx_[r0], &wy_[r0], &wz_[r0], m, tnear, tfar, hits);
      } else {
        for (std::size_t i = r0; i < r0 + m; ++i) {
          const Eigen::Vector3f d = R * Eigen::Vector3f(p.x[i], p.y[i], p.z[i]);
          wx_[i] = d.x();
          wy_[i] = d.y();
          wz_[i] = d.z();
        }
        caster_->cast(o, &wx_[r0], &wy_[r0], &wz_[r0], m, tnear, tfar, hits);
      }
      for (std::size_t i = 0; i < m; ++i) {
        const std::size_t r = r0 + i;
        RayHit& h = hits[i];
        range_[r] = -1.f;
        if (h.t < 0 || p.blocked[r]) continue;
        const ObjectInfo* obj = &object_of(h.layer, h.primitive);
        if (obj->transmission > 0.f) {
          // Foliage and fences let part of the beams through.
          const Eigen::Vector3f d(wx_[r], wy_[r], wz_[r]);
          const Eigen::Vector3f origin = distort ? Eigen::Vector3f(ox_[r], oy_[r], oz_[r]) : o;
          const RayHit last = trace_through(*caster_, origin, d, tfar, h, key, static_cast<std::uint32_t>(r),
                                            [&](const RayHit& x) { return object_of(x.layer, x.primitive).transmission; });
          if (last.t < 0) continue;
          h = last;
          obj = &object_of(last.layer, last.primitive);
        }
        const Return ret = make_return(s, key, static_cast<std::uint32_t>(r), h, obj->reflectivity);
        if (!ret.valid) continue;
        range_[r] = ret.range;
        intensity_[r] = ret.intensity;
        label_[r] = PointLabel{obj->semantic, obj->instance}.encode();
      }
    }
  };
  const std::size_t steps = static_cast<std::size_t>(p.steps);
  const std::size_t threads = std::clamp<std::size_t>(static_cast<std::size_t>(cfg_.output.threads), 1, steps);
  std::vector<std::thread> pool;
  for (std::size_t t = 1; t < threads; ++t) pool.emplace_back(work, steps * t / threads, steps * (t + 1) / threads);
  work(0, steps / threads);
  for (auto& th : pool) th.join();

  out.frame = k;
  out.points.clear();
  out.labels.clear();
  out.points.reserve(p.size());
  out.labels.reserve(p.size());
  for (std::size_t b = 0; b < beams; ++b)
    for (std::size_t a = 0; a < steps; ++a) {
      const std::size_t r = a * beams + b;
      if (range_[r] < 0) continue;
      const float d = range_[r];
      out.points.push_back({p.x[r] * d, p.y[r] * d, p.z[r] * d, intensity_[r]});
      out.labels.push_back(PointLabel::decode(label_[r]));
    }
}

}  // namespace segmap::sim
