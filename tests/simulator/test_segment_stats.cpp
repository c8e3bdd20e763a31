// Segment-level figures of segmap-scan-stats (--segment-stats): the features of a planted box
// against values worked out by hand, the planar-patch noise of planes with known Gaussian noise,
// and one CSV row per segment from the app.

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <sstream>
#include <tuple>

#include <catch2/catch.hpp>

#include "segmap/io/kitti.hpp"
#include "segmap/io/semantic_classes.hpp"
#include "segmap/segmentation/pipeline.hpp"
#include "segmap/sim/scan_stats.hpp"
#include "test_support.hpp"

using namespace segmap;
using namespace segmap::sim;

namespace {

// The surface of a box: the points of a 0.1 m lattice with half-step offsets (x -0.95..0.95,
// y -0.45..0.45, z -0.35..0.35 around `centre`) that lie on a face.
std::vector<Eigen::Vector3f> box_surface(const Eigen::Vector3d& centre) {
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i < 20; ++i)
    for (int j = 0; j < 10; ++j)
      for (int k = 0; k < 8; ++k) {
        if (i != 0 && i != 19 && j != 0 && j != 9 && k != 0 && k != 7) continue;
        pts.emplace_back((centre + Eigen::Vector3d(-0.95 + 0.1 * i, -0.45 + 0.1 * j, -0.35 + 0.1 * k)).cast<float>());
      }
  return pts;
}

std::vector<Eigen::Vector3f> flat_ground(double z, double half, double step) {
  std::vector<Eigen::Vector3f> g;
  for (double x = -half; x <= half; x += step)
    for (double y = -half; y <= half; y += step) g.emplace_back(float(x), float(y), float(z));
  return g;
}

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

TEST_CASE("segment stats: a planted box has the extents, grid cells, density and ground remnants worked out by hand",
          "[simulator][segment-stats]") {
  // The box stands 0.05 m above a flat ground at z = 0: its centre is 0.4 m up.
  const Eigen::Vector3d centre(12.0, -4.0, 0.4);
  const auto box = box_surface(centre);
  // 20 x 10 x 8 lattice points minus the 18 x 8 x 6 inside.
  REQUIRE(box.size() == 736u);
  const auto ground_pts = flat_ground(0.0, 20.0, 0.25);
  std::vector<Eigen::Vector3f> all = ground_pts;
  all.insert(all.end(), box.begin(), box.end());
  const GroundHeightGrid ground(ground_pts, all, 1.0, 3.0);
  std::vector<std::uint32_t> returns(box.size(), 2);
  std::vector<PointLabel> labels(box.size(), PointLabel{semantic_id::kBuilding, 0});
  for (std::size_t i = 0; i < 136; ++i) labels[i * 5].semantic = semantic_id::kVegetation;
  Pose T = Pose::Identity();
  T.translation() = Eigen::Vector3d(0, 0, 1.73);

  const SegmentFeatures f = segment_features(box, returns, labels, T, &ground);
  CHECK(f.points == 736u);
  CHECK(f.raw_returns == 1472u);
  CHECK(f.range_m == Approx((centre - T.translation()).norm()).margin(1e-5));
  CHECK(f.centroid_z_sensor_m == Approx(0.4 - 1.73).margin(1e-5));
  CHECK(f.extent_pca1_m == Approx(1.9).margin(1e-5));
  CHECK(f.extent_pca2_m == Approx(0.9).margin(1e-5));
  CHECK(f.extent_pca3_m == Approx(0.7).margin(1e-5));
  CHECK(f.extent_z_m == Approx(0.7).margin(1e-5));
  // The same features as libsegmap's baseline descriptor.
  const auto e = description::eigenvalue_features(box);
  CHECK(f.eigen.linearity == Approx(e.linearity));
  CHECK(f.eigen.scattering == Approx(e.scattering));
  // Every side is shorter than 32 (16) cells of 0.1 m, so the voxel side is 0.1 m everywhere
  // and each lattice point, half a step off the cell edges, has a cell of its own.
  CHECK(f.grid_scale.x() == Approx(0.1f));
  CHECK(f.grid_scale.y() == Approx(0.1f));
  CHECK(f.grid_scale.z() == Approx(0.1f));
  CHECK(f.grid_occupied == 736u);
  CHECK(f.grid_fraction == Approx(736.0 / (32 * 32 * 16)));
  CHECK(f.grid_outside_fraction == 0.0);
  // 0.5 m cells: x 11.05..12.95 spans 4, y -4.45..-3.55 spans 2, z 0.05..0.75 spans 2, all touched.
  CHECK(f.surface_m2 == Approx(16 * 0.25));
  CHECK(f.voxels_per_m2 == Approx(736 / 4.0));
  CHECK(f.returns_per_m2 == Approx(1472 / 4.0));
  CHECK(f.voxels_per_m == Approx(736 / 1.9).epsilon(1e-5));
  // Within 0.3 m of the ground: the bottom face (200) and the rings at 0.15 and 0.25 m (56 each).
  std::size_t near_oracle = 0;
  for (const auto& p : box) near_oracle += p.z() < 0.3f ? 1 : 0;
  CHECK(near_oracle == 312u);
  CHECK(f.near_ground_fraction == Approx(312.0 / 736.0));
  CHECK(f.bottom_above_ground_m == Approx(0.05).margin(1e-5));
  CHECK(f.ground_z_sensor_m == Approx(-1.73).margin(1e-6));
  CHECK(f.ground_source == GroundSource::kGroundPoints);
  CHECK(f.majority_class == "building");
  CHECK(f.majority_semantic == semantic_id::kBuilding);
  CHECK(f.label_purity == Approx(600.0 / 736.0));

  // No ground point within reach: the lowest scan points around stand in (the box's own bottom).
  const GroundHeightGrid far_ground(flat_ground(0.0, 2.0, 0.25), box, 1.0, 3.0);
  const SegmentFeatures g = segment_features(box, {}, {}, T, &far_ground);
  CHECK(g.ground_source == GroundSource::kLowestPoints);
  CHECK(g.bottom_above_ground_m == Approx(0.0).margin(1e-6));
  CHECK(g.raw_returns == 0u);
  CHECK(std::isnan(g.returns_per_m2));
  CHECK(g.majority_class.empty());
}

TEST_CASE("segment stats: planar patches give the RMS noise of planes with known Gaussian noise",
          "[simulator][segment-stats]") {
  std::mt19937 rng(7);
  std::normal_distribution<float> road_noise(0.f, 0.01f), wall_noise(0.f, 0.03f);
  std::uniform_real_distribution<float> u(-0.2f, 0.2f);
  PointCloud pts;
  // Road 4 x 4 m at z = -1.73 (sigma 1 cm), wall 4 x 2 m at x = 8.25 (sigma 3 cm), 2 cm apart.
  for (int i = 0; i < 200; ++i)
    for (int j = 0; j < 200; ++j) pts.push_back({2.f + 0.02f * i, -2.f + 0.02f * j, -1.73f + road_noise(rng), 0.3f});
  for (int j = 0; j < 200; ++j)
    for (int k = 0; k < 100; ++k) pts.push_back({8.25f + wall_noise(rng), -2.f + 0.02f * j, -1.f + 0.02f * k, 0.3f});
  // A ball of scattered points in one cell is no plane.
  for (int n = 0; n < 200; ++n) pts.push_back({20.25f + u(rng), 0.25f + u(rng), 0.25f + u(rng), 0.3f});

  std::size_t tested = 0;
  const auto patches = planar_patches(pts, {}, &tested);
  CHECK(tested == 64u + 32u + 1u);
  std::vector<double> road, wall;
  for (const auto& p : patches) {
    if (p.kind == PatchKind::kHorizontal) road.push_back(p.rms_m);
    if (p.kind == PatchKind::kVertical) wall.push_back(p.rms_m);
  }
  CHECK(road.size() == 64u);
  CHECK(wall.size() == 32u);
  CHECK(patches.size() == 96u);
  std::sort(road.begin(), road.end());
  std::sort(wall.begin(), wall.end());
  CHECK(road[road.size() / 2] == Approx(0.01).epsilon(0.05));
  CHECK(wall[wall.size() / 2] == Approx(0.03).epsilon(0.05));

  // Oracle for the road cells: the RMS of z about the cell's mean z (the true plane is
  // horizontal); the fitted plane can only be as close or a little closer.
  std::map<std::pair<int, int>, std::vector<double>> cells;
  for (std::size_t i = 0; i < 40000; ++i)
    cells[{int(std::floor(pts[i].x / 0.5f)), int(std::floor(pts[i].y / 0.5f))}].push_back(pts[i].z);
  std::vector<double> oracle;
  for (auto& [k, z] : cells) {
    double m = 0, s = 0;
    for (double v : z) m += v;
    m /= double(z.size());
    for (double v : z) s += (v - m) * (v - m);
    oracle.push_back(std::sqrt(s / double(z.size())));
  }
  std::sort(oracle.begin(), oracle.end());
  REQUIRE(oracle.size() == road.size());
  for (std::size_t i = 0; i < road.size(); ++i) {
    CHECK(road[i] <= oracle[i] + 1e-7);
    CHECK(road[i] >= 0.98 * oracle[i]);
  }
}

TEST_CASE("segment stats: one CSV row per segment, raw returns counted before voxelization",
          "[simulator][segment-stats][e2e]") {
  // A flat road under the sensor and two boxes standing 0.7 m above it, every box point given
  // twice (two returns in each 0.1 m voxel). The pose moves by whole voxels, so that every box
  // point stays in a voxel of its own.
  io::Scan scan;
  scan.frame = 3;
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> jitter(-0.02f, 0.02f);
  for (const auto& p : flat_ground(-1.73, 15.0, 0.1)) {
    scan.points.push_back({p.x(), p.y(), p.z(), 0.2f});
    scan.labels.push_back({semantic_id::kRoad, 0});
  }
  std::size_t box_points = 0;
  for (const auto& [c, sem] : {std::make_pair(Eigen::Vector3d(8.0, 3.0, -0.63), semantic_id::kCar),
                               std::make_pair(Eigen::Vector3d(-6.0, -7.0, -0.63), semantic_id::kBuilding)})
    for (const auto& p : box_surface(c)) {
      ++box_points;
      for (int r = 0; r < 2; ++r) {
        scan.points.push_back({p.x() + jitter(rng), p.y() + jitter(rng), p.z() + jitter(rng), 0.4f});
        scan.labels.push_back({sem, 1});
      }
    }
  Pose T = Pose::Identity();
  T.translation() = Eigen::Vector3d(100.0, 50.0, 0.0);
  const segmentation::SegmentationPipelineConfig seg;
  const SegmentScanStats s = segment_scan_stats(scan, T, seg, {}, "07");
  REQUIRE(s.segments.size() == 2u);
  std::set<std::string> classes;
  for (const auto& f : s.segments) {
    CHECK(f.points == 736u);
    CHECK(f.raw_returns == 2 * 736u);
    CHECK(f.frame == 3u);
    CHECK(f.sequence == "07");
    CHECK(f.extent_z_m == Approx(0.7).margin(0.05));
    CHECK(f.near_ground_fraction == 0.0);
    CHECK(f.bottom_above_ground_m == Approx(0.75).margin(0.05));
    CHECK(f.ground_z_sensor_m == Approx(-1.73).margin(0.01));
    classes.insert(f.majority_class);
  }
  CHECK(box_points == 2 * 736u);
  CHECK(classes == std::set<std::string>{"building", "vehicle"});
  ScanStats counts = scan_stats(scan);
  add_segment_counts(s, counts);
  CHECK(counts.segments == 2u);
  CHECK(counts.segment_classes[static_cast<std::size_t>(StatClass::kVehicle)] == 1u);

  // The app on the same scan, written as a KITTI sequence with that pose: the same rows.
  test::TempDir dir("segment-stats");
  io::KittiWriter w(dir.path(), "07");
  w.write_calibration({});
  w.write_times({0.0, 0.1, 0.2, 0.3});
  w.write_poses({Pose::Identity(), Pose::Identity(), Pose::Identity(), T});
  w.write_scan(3, scan.points);
  w.write_labels(3, scan.labels);
  const auto csv = dir / "seg.csv";
  const auto r = test::run_command(test::app_path("segmap-scan-stats") + " --kitti " + dir.path().string() +
                                   " --sequence 07 --segment-stats " + csv.string());
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  std::string expected = segment_csv_header();
  for (const auto& f : s.segments) expected += segment_csv_row(f);
  CHECK(slurp(csv) == expected);
  const std::string planar = slurp(dir / "seg_planar.csv");
  CHECK(static_cast<std::size_t>(std::count(planar.begin(), planar.end(), '\n')) == 1 + s.patches.size());
  CHECK(r.output.find("| points | 736 |") != std::string::npos);
  CHECK(r.output.find("segments per scan    2.0") != std::string::npos);

  // --frames picks frames that must be present.
  const auto bad = test::run_command(test::app_path("segmap-scan-stats") + " --kitti " + dir.path().string() +
                                     " --sequence 07 --frames 1-3 --segment-stats " + csv.string());
  CHECK(bad.exit_code != 0);
  CHECK(bad.output.find("frame 1 is not in") != std::string::npos);
}

TEST_CASE("segment stats: a real KITTI scan gives a row per segment with plausible figures", "[simulator][segment-stats]") {
  const auto root = test::kitti_fixtures("segment stats on real KITTI");
  if (!root) return;
  const auto seq = io::KittiSequence::open(*root, "08");
  const auto scan = seq.read_scan_deskewed(720);
  const segmentation::SegmentationPipelineConfig seg;
  const SegmentScanStats s = segment_scan_stats(scan, seq.pose_velo(720), seg, {}, "08");
  segmentation::SegmentationPipeline pipe(seg);
  pipe.process(scan.points, scan.labels, seq.pose_velo(720), 0.0, 720);
  CHECK(s.segments.size() == pipe.segments().size());
  REQUIRE(s.segments.size() > 10u);
  std::vector<double> ground;
  for (const auto& f : s.segments) {
    CHECK(f.points >= static_cast<std::size_t>(seg.tracks.min_segment_points));
    CHECK(f.raw_returns >= f.points);
    CHECK(!f.majority_class.empty());
    CHECK(f.grid_occupied <= f.points);
    ground.push_back(f.ground_z_sensor_m);
  }
  std::sort(ground.begin(), ground.end());
  // The road is about 1.73 m under the sensor.
  CHECK(ground[ground.size() / 2] == Approx(-1.73).margin(0.4));
  std::vector<double> road;
  for (const auto& p : s.patches)
    if (p.kind == PatchKind::kHorizontal) road.push_back(p.rms_m);
  REQUIRE(road.size() > 100u);
  std::sort(road.begin(), road.end());
  CHECK(road[road.size() / 2] < 0.02);
}
