#pragma once
// Two scans of five planted objects of distinct shapes (a car-sized box, a wall, a pole, a round
// kiosk, a column), seen whole from two poses 3 m and 25 degrees apart, written in the KITTI
// layout (identity Tr, no ground, no labels): segments whose correspondence is known.

#include <cmath>
#include <filesystem>
#include <vector>

#include <Eigen/Geometry>

#include "segmap/io/kitti.hpp"

namespace segmap::test {

struct PlantedScans {
  std::vector<Eigen::Vector3f> centres;  ///< world centroid of each object's points
  PoseList poses;                        ///< of scans 0 and 1
};

namespace planted_detail {
// Points on the surface of an axis-aligned box (no bottom face) every `step` metres.
inline void add_box(std::vector<Eigen::Vector3f>& out, Eigen::Vector3f lo, Eigen::Vector3f hi, float step = 0.04f) {
  for (float x = lo.x(); x <= hi.x(); x += step)
    for (float y = lo.y(); y <= hi.y(); y += step) out.push_back({x, y, hi.z()});
  for (float z = lo.z(); z <= hi.z(); z += step) {
    for (float x = lo.x(); x <= hi.x(); x += step) out.push_back({x, lo.y(), z}), out.push_back({x, hi.y(), z});
    for (float y = lo.y(); y <= hi.y(); y += step) out.push_back({lo.x(), y, z}), out.push_back({hi.x(), y, z});
  }
}
inline void add_cylinder(std::vector<Eigen::Vector3f>& out, Eigen::Vector3f base, float r, float h,
                         float step = 0.04f) {
  const int around = int(2 * float(M_PI) * r / step) + 1;
  for (float z = 0; z <= h; z += step)
    for (int k = 0; k < around; ++k) {
      const float a = 2 * float(M_PI) * float(k) / float(around);
      out.push_back(base + Eigen::Vector3f(r * std::cos(a), r * std::sin(a), z));
    }
}
}  // namespace planted_detail

/// Writes <root>/sequences/00 (scans 0 and 1, calib, times) and <root>/poses/00.txt.
inline PlantedScans write_planted_scans(const std::filesystem::path& root) {
  using namespace planted_detail;
  PlantedScans out;
  std::vector<Eigen::Vector3f> world;
  auto planted = [&](auto add) {
    const std::size_t before = world.size();
    add();
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (std::size_t i = before; i < world.size(); ++i) c += world[i].cast<double>();
    out.centres.push_back((c / double(world.size() - before)).cast<float>());
  };
  planted([&] { add_box(world, {6, -4, 0}, {10, -2, 1.5f}); });
  planted([&] { add_box(world, {-9, 5, 0}, {-2, 5.6f, 5}); });
  planted([&] { add_cylinder(world, {4, 6, 0}, 0.15f, 5); });
  planted([&] { add_cylinder(world, {-6, -7, 0}, 1.2f, 2.5f); });
  planted([&] { add_box(world, {14, 3, 0}, {15, 4, 3}); });
  Pose T0 = Pose::Identity(), T1 = Pose::Identity();
  T0.translation() = Eigen::Vector3d(0, 0, 1.7);
  T1.linear() = Eigen::AngleAxisd(25 * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T1.translation() = Eigen::Vector3d(3, 0.5, 1.7);
  out.poses = {T0, T1};
  io::KittiWriter w(root, "00");
  w.write_calibration(io::Calibration{});
  for (std::size_t f = 0; f < 2; ++f) {
    PointCloud scan;
    for (const auto& p : world) {
      const Eigen::Vector3f s = (out.poses[f].inverse() * p.cast<double>()).cast<float>();
      scan.push_back(PointXYZI{s.x(), s.y(), s.z(), 0.5f});
    }
    w.write_scan(f, scan);
  }
  w.write_poses(out.poses);
  w.write_times({0.0, 0.1});
  return out;
}

}  // namespace segmap::test
