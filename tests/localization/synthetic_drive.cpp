#include "synthetic_drive.hpp"

#include <cmath>

#include "segmap/io/kitti.hpp"

namespace segmap::test {

namespace {
void add_box(std::vector<Eigen::Vector3f>& out, Eigen::Vector3f c, Eigen::Vector3f size, float yaw, float spacing) {
  const Eigen::Matrix3f R = Eigen::AngleAxisf(yaw, Eigen::Vector3f::UnitZ()).toRotationMatrix();
  // Four walls and a roof.
  for (int face = 0; face < 5; ++face) {
    const int a = face < 4 ? (face % 2 == 0 ? 0 : 1) : 0;  // spanning axes
    const float ext_u = face < 4 ? size[a] : size[0];
    const float ext_v = face < 4 ? size[2] : size[1];
    for (float u = 0; u <= ext_u; u += spacing)
      for (float v = 0; v <= ext_v; v += spacing) {
        Eigen::Vector3f p;
        if (face == 0) p = {u, 0, v};
        else if (face == 1) p = {size[0], u, v};
        else if (face == 2) p = {u, size[1], v};
        else if (face == 3) p = {0, u, v};
        else p = {u, v, size[2]};
        p -= Eigen::Vector3f(size[0] / 2, size[1] / 2, 0);
        out.push_back(c + R * p);
      }
  }
}
void add_cylinder(std::vector<Eigen::Vector3f>& out, Eigen::Vector3f c, float r, float h, float spacing) {
  const int n = std::max(6, static_cast<int>(2 * M_PI * r / spacing));
  for (int i = 0; i < n; ++i) {
    const float a = 2.f * float(M_PI) * float(i) / float(n);
    for (float z = 0; z <= h; z += spacing) out.emplace_back(c.x() + r * std::cos(a), c.y() + r * std::sin(a), c.z() + z);
  }
}
}  // namespace

SyntheticTown::SyntheticTown(unsigned seed, double spacing) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u01(0, 1);
  const auto sp = static_cast<float>(spacing);
  // Objects every ~9 m along both sides of the road, 6-14 m from its centre line.
  for (double s = 0; s < perimeter(); s += 9.0) {
    for (int side : {-1, 1}) {
      const Pose p = road_pose(s + 4.0 * u01(rng), side * (6.0 + 8.0 * u01(rng)));
      const Eigen::Vector3f c = p.translation().cast<float>() + Eigen::Vector3f(0, 0, 0.05f);
      if (u01(rng) < 0.6f) {
        add_box(points, c, {1.f + 5.f * u01(rng), 1.f + 4.f * u01(rng), 1.f + 7.f * u01(rng)},
                float(M_PI) * u01(rng), sp);
      } else {
        add_cylinder(points, c, 0.2f + 1.0f * u01(rng), 2.f + 6.f * u01(rng), sp);
      }
    }
  }
}

Pose SyntheticTown::road_pose(double s, double lateral, bool reverse) const {
  s = std::fmod(s, perimeter());
  if (s < 0) s += perimeter();
  Eigen::Vector2d pos, dir;
  if (s < width) pos = {s, 0}, dir = {1, 0};
  else if (s < width + height) pos = {width, s - width}, dir = {0, 1};
  else if (s < 2 * width + height) pos = {width - (s - width - height), height}, dir = {-1, 0};
  else pos = {0, height - (s - 2 * width - height)}, dir = {0, -1};
  const Eigen::Vector2d left(-dir.y(), dir.x());
  pos += lateral * left;
  if (reverse) dir = -dir;
  Pose T = Pose::Identity();
  T.linear() = Eigen::AngleAxisd(std::atan2(dir.y(), dir.x()), Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(pos.x(), pos.y(), 1.73);
  return T;
}

PointCloud SyntheticTown::scan(const Pose& T_w_sensor, double range) const {
  const Eigen::Isometry3f inv = T_w_sensor.inverse().cast<float>();
  const auto r2 = static_cast<float>(range * range);
  const Eigen::Vector3f c = T_w_sensor.translation().cast<float>();
  PointCloud out;
  for (const Eigen::Vector3f& p : points) {
    const Eigen::Vector2f d = (p - c).head<2>();
    if (d.squaredNorm() > r2) continue;
    const Eigen::Vector3f q = inv * p;
    out.push_back({q.x(), q.y(), q.z(), 0.f});
  }
  return out;
}

PoseList drifting_odometry(const PoseList& gt, double scale_error, double yaw_bias, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  PoseList od{gt.front()};
  for (std::size_t i = 1; i < gt.size(); ++i) {
    Pose d = gt[i - 1].inverse() * gt[i];
    d.translation() *= 1.0 + scale_error;
    d.translation() += 0.005 * Eigen::Vector3d(n(rng), n(rng), 0.0);
    d.linear() = d.linear() * Eigen::AngleAxisd(yaw_bias + 0.0002 * n(rng), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    od.push_back(od.back() * d);
  }
  return od;
}

segmentation::SegmentationPipelineConfig synthetic_town_segmentation() {
  segmentation::SegmentationPipelineConfig c;
  c.ground_removal.enabled = false;  // the synthetic town has no ground
  c.local_map.radius_m = 40.0;
  c.local_map.voxel_size_m = 0.2;
  c.euclidean.growing_radius_m = 0.35;
  c.tracks.min_segment_points = 40;
  return c;
}

PoseList write_town_drive(const SyntheticTown& town, const std::filesystem::path& root, double laps, double step_m,
                          bool odometry) {
  PoseList gt;
  for (double s = 0; s < laps * town.perimeter(); s += step_m) gt.push_back(town.road_pose(s));
  io::KittiWriter w(root, "00");
  w.write_calibration({});
  std::vector<double> times;
  for (std::size_t i = 0; i < gt.size(); ++i) {
    w.write_scan(i, town.scan(gt[i]));
    times.push_back(0.4 * double(i));
  }
  w.write_times(times);
  w.write_poses(gt);  // Tr = identity: cam0 = velodyne
  if (odometry) io::write_poses_file(root / "odometry/00.txt", drifting_odometry(gt, 0.01, 0.002, 3));
  return gt;
}

}  // namespace segmap::test
