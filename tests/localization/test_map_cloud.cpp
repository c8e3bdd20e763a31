// Prior dense maps (localization/map_cloud.hpp, io/point_cloud_file.hpp; segmap-localize
// --map-cloud): a dense cloud accumulated from simulated scans of the synthetic town, written by
// PCL (PCD and PLY), read back and segmented in tiles into a segment map against which scans of
// the same place localize; bad files give one line naming the file.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <random>
#include <regex>

#include <catch2/catch.hpp>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "segmap/common/error.hpp"
#include "segmap/io/kitti.hpp"
#include "segmap/io/point_cloud_file.hpp"
#include "segmap/localization/map_cloud.hpp"
#include "segmap/localization/segmap_system.hpp"
#include "synthetic_drive.hpp"
#include "test_support.hpp"

using namespace segmap;
using namespace segmap::localization;
namespace fs = std::filesystem;

namespace {

// The town seen from a scan every 20 m of one lap, accumulated in the world frame with 1 cm of
// noise (seeded): a dense map of about 1.5 M points where every object is seen from several places.
struct DenseTown {
  test::SyntheticTown town{3, 0.2};
  std::vector<Eigen::Vector3f> cloud;
  DenseTown() {
    std::mt19937 rng(5);
    std::normal_distribution<float> noise(0.f, 0.01f);
    for (double s = 0; s < town.perimeter(); s += 20.0) {
      const Pose T = town.road_pose(s);
      const Eigen::Isometry3f Tf = T.cast<float>();
      for (const PointXYZI& p : town.scan(T))
        cloud.push_back(Tf * p.xyz() + Eigen::Vector3f(noise(rng), noise(rng), noise(rng)));
    }
  }
};
const DenseTown& dense_town() {
  static const DenseTown t;
  return t;
}

pcl::PointCloud<pcl::PointXYZ> to_pcl(const std::vector<Eigen::Vector3f>& pts) {
  pcl::PointCloud<pcl::PointXYZ> c;
  for (const auto& p : pts) c.push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  return c;
}

SegMapSystemConfig query_config() {
  SegMapSystemConfig c;
  c.mode = "map-query";
  c.map_scans = 0;
  c.segmentation = test::synthetic_town_segmentation();
  return c;
}

// Queries as in test_map_file.cpp: the other way round, 2 m to the side, in an odometry frame far
// from the map's.
std::vector<ScanReport> run_queries(const test::SyntheticTown& town, SegMapSystem& system) {
  Pose T_odom_world = Pose::Identity();
  T_odom_world.linear() = Eigen::AngleAxisd(0.6, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T_odom_world.translation() = Eigen::Vector3d(40, -25, 3);
  std::vector<ScanReport> out;
  std::size_t f = 1000;
  for (double s = 400; s > 300; s -= 2.5) {
    const Pose gt = town.road_pose(s, 2.0, /*reverse=*/true);
    const PointCloud scan = town.scan(gt);
    out.push_back(system.process({&scan, nullptr, T_odom_world * gt, 0.0, f++, gt}));
  }
  return out;
}

recognition::SegmentMap cloud_map(const std::vector<Eigen::Vector3f>& pts, description::SegmentDescriber& d,
                                  MapCloudReport* rep = nullptr, MapCloudConfig mc = {}) {
  const SegMapSystemConfig c = query_config();
  return segment_map_cloud(pts, mc, c.segmentation, c.localizer, d, c.map, rep);
}

std::string read_error(const fs::path& p, bool drop_non_finite = true) {
  try {
    io::read_point_cloud_file(p, drop_non_finite);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

void truncate_to(const fs::path& p, double fraction) {
  const auto n = fs::file_size(p);
  fs::resize_file(p, static_cast<std::uintmax_t>(double(n) * fraction));
}

}  // namespace

TEST_CASE("map cloud: a PCD written by PCL segments into a map that scans of the place localize against",
          "[localization][map_cloud]") {
  test::TempDir tmp("segmap-map-cloud");
  const DenseTown& t = dense_town();
  REQUIRE(pcl::io::savePCDFileBinary((tmp / "prior.pcd").string(), to_pcl(t.cloud)) == 0);
  const io::PointCloudFile file = io::read_point_cloud_file(tmp / "prior.pcd");
  CHECK(file.format == "pcd");
  CHECK(file.non_finite == 0);
  REQUIRE(file.points.size() == t.cloud.size());
  CHECK(file.points[12345] == t.cloud[12345]);

  auto describer = description::make_eigen_describer();
  MapCloudReport rep;
  recognition::SegmentMap map = cloud_map(file.points, *describer, &rep);
  CHECK(rep.points == t.cloud.size());
  CHECK(rep.tiles_segmented > 10);
  CHECK(rep.virtual_poses.size() == rep.tiles_segmented);
  CHECK(rep.segments_owned < rep.segments_completed);  // the margins see segments of the neighbours
  // The town has 2 objects every 9 m of its 520 m road: about 116.
  CHECK(map.size() > 90);
  CHECK(map.size() < 140);

  SegMapSystem system(query_config(), *describer, 0, std::move(map));
  const std::vector<ScanReport> out = run_queries(t.town, system);
  std::size_t localized = 0;
  double worst = 0, sum = 0;
  for (const ScanReport& r : out) {
    CHECK(r.role == ScanRole::kQuery);
    if (!r.localized) continue;
    ++localized;
    REQUIRE(r.has_error);
    worst = std::max(worst, r.error_m);
    sum += r.error_m;
  }
  std::printf("map cloud (PCD): %zu points, %zu tiles, %zu segments; %zu of %zu queries localized, error mean %.3f m, "
              "max %.3f m\n",
              rep.points, rep.tiles_segmented, rep.segments_inserted, localized, out.size(),
              localized ? sum / double(localized) : 0.0, worst);
  CHECK(localized >= out.size() * 3 / 4);
  CHECK(worst < 0.5);
}

TEST_CASE("map cloud: the PLY path gives the PCD path's map; same input, same map", "[localization][map_cloud]") {
  test::TempDir tmp("segmap-map-cloud-ply");
  const DenseTown& t = dense_town();
  const auto pc = to_pcl(t.cloud);
  REQUIRE(pcl::io::savePCDFileBinary((tmp / "prior.pcd").string(), pc) == 0);
  REQUIRE(pcl::io::savePLYFileBinary((tmp / "prior.PLY").string(), pc) == 0);
  const io::PointCloudFile pcd = io::read_point_cloud_file(tmp / "prior.pcd");
  const io::PointCloudFile ply = io::read_point_cloud_file(tmp / "prior.PLY");
  CHECK(ply.format == "ply");
  REQUIRE(ply.points == pcd.points);
  auto describer = description::make_eigen_describer();
  const recognition::SegmentMap a = cloud_map(pcd.points, *describer), b = cloud_map(ply.points, *describer);
  REQUIRE(a.slots() == b.slots());
  REQUIRE(a.size() > 90);
  for (std::uint32_t s = 0; s < a.slots(); ++s) {
    CHECK(a.alive(s) == b.alive(s));
    CHECK(a.entry(s).id == b.entry(s).id);
    CHECK(a.entry(s).centroid == b.entry(s).centroid);
    CHECK((a.descriptor(s) - b.descriptor(s)).cwiseAbs().maxCoeff() == 0.0f);
  }
}

TEST_CASE("map cloud: tiles keep an object once, whole", "[localization][map_cloud]") {
  // One tile over the whole town (no edges) against 20 m tiles (many edges that cut objects).
  const DenseTown& t = dense_town();
  auto describer = description::make_eigen_describer();
  MapCloudConfig one, small;
  one.tile_size_m = 200;
  one.tile_margin_m = 0;
  small.tile_size_m = 20;
  small.tile_margin_m = 10;
  MapCloudReport r1, r2;
  const recognition::SegmentMap whole = cloud_map(t.cloud, *describer, &r1, one);
  const recognition::SegmentMap tiled = cloud_map(t.cloud, *describer, &r2, small);
  CHECK(r1.tiles_segmented == 1);
  CHECK(r2.tiles_segmented > 20);
  std::printf("map cloud: one tile %zu segments, 20 m tiles %zu segments\n", whole.size(), tiled.size());
  CHECK(tiled.size() == whole.size());
  std::size_t matched = 0;
  for (std::uint32_t s = 0; s < whole.slots(); ++s) {
    if (!whole.alive(s)) continue;
    bool found = false;
    for (std::uint32_t k : tiled.within(whole.entry(s).centroid, 0.05))
      // To a voxel: a point's round trip through the virtual sensor's frame (float) can move it
      // into the neighbouring voxel, and the two maps' virtual sensors differ.
      found = found || std::abs(double(tiled.entry(k).num_points) - double(whole.entry(s).num_points)) <=
                           0.01 * double(whole.entry(s).num_points);
    matched += found ? 1 : 0;
  }
  CHECK(matched == whole.size());
}

TEST_CASE("map cloud: bad files give one line naming the file", "[localization][map_cloud]") {
  test::TempDir tmp("segmap-map-cloud-errors");
  pcl::PointCloud<pcl::PointXYZ> small;
  for (int i = 0; i < 1000; ++i) small.push_back(pcl::PointXYZ(float(i) * 0.1f, 1.f, 2.f));

  SECTION("missing file") {
    const std::string e = read_error(tmp / "nope.pcd");
    CHECK_THAT(e, Catch::Contains((tmp / "nope.pcd").string()) && Catch::Contains("no such file"));
  }
  SECTION("unknown extension") {
    test::write_text(tmp / "cloud.xyz", "1 2 3\n");
    const std::string e = read_error(tmp / "cloud.xyz");
    CHECK_THAT(e, Catch::Contains((tmp / "cloud.xyz").string()) && Catch::Contains("expected .pcd or .ply"));
  }
  SECTION("truncated PCD") {
    REQUIRE(pcl::io::savePCDFileBinary((tmp / "cut.pcd").string(), small) == 0);
    truncate_to(tmp / "cut.pcd", 0.6);
    const std::string e = read_error(tmp / "cut.pcd");
    CHECK_THAT(e, Catch::Contains((tmp / "cut.pcd").string()) && Catch::Contains("corrupt"));
  }
  SECTION("truncated PLY") {
    REQUIRE(pcl::io::savePLYFileBinary((tmp / "cut.ply").string(), small) == 0);
    truncate_to(tmp / "cut.ply", 0.6);
    const std::string e = read_error(tmp / "cut.ply");
    CHECK_THAT(e, Catch::Contains((tmp / "cut.ply").string()) && Catch::Contains("corrupt"));
  }
  SECTION("not a point cloud") {
    test::write_text(tmp / "text.pcd", "hello\n");
    const std::string e = read_error(tmp / "text.pcd");
    CHECK_THAT(e, Catch::Contains((tmp / "text.pcd").string()) && Catch::Contains("corrupt"));
  }
  SECTION("empty cloud") {
    test::write_text(tmp / "empty.pcd",
                     "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 0\n"
                     "HEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 0\nDATA ascii\n");
    const std::string e = read_error(tmp / "empty.pcd");
    CHECK_THAT(e, Catch::Contains((tmp / "empty.pcd").string()) && Catch::Contains("empty"));
  }
  SECTION("NaN points: dropped and counted, or an error") {
    pcl::PointCloud<pcl::PointXYZ> c = small;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    for (int i = 0; i < 1000; i += 100) c[std::size_t(i)].y = nan;
    c[5].z = std::numeric_limits<float>::infinity();
    c.is_dense = false;
    REQUIRE(pcl::io::savePCDFileBinary((tmp / "nan.pcd").string(), c) == 0);
    const io::PointCloudFile f = io::read_point_cloud_file(tmp / "nan.pcd", true);
    CHECK(f.non_finite == 11);
    CHECK(f.points.size() == 989);
    const std::string e = read_error(tmp / "nan.pcd", false);
    CHECK_THAT(e, Catch::Contains((tmp / "nan.pcd").string()) && Catch::Contains("11 of 1000 points") &&
                      Catch::Contains("non-finite"));
    for (auto& p : c) p.x = nan;
    REQUIRE(pcl::io::savePCDFileBinary((tmp / "allnan.pcd").string(), c) == 0);
    CHECK_THAT(read_error(tmp / "allnan.pcd"),
               Catch::Contains((tmp / "allnan.pcd").string()) && Catch::Contains("no finite point"));
  }
}

TEST_CASE("segmap-localize --map-cloud: map-query against a PCD prior; misuse is one clear line",
          "[localization][map_cloud][app][e2e]") {
  test::TempDir tmp("segmap-map-cloud-app");
  const DenseTown& t = dense_town();
  REQUIRE(pcl::io::savePCDFileBinary((tmp / "prior.pcd").string(), to_pcl(t.cloud)) == 0);
  {  // A drive of the same place: 100 m the other way round, 2 m to the side.
    PoseList gt;
    for (double s = 400; s > 300; s -= 2.5) gt.push_back(t.town.road_pose(s, 2.0, /*reverse=*/true));
    io::KittiWriter w(tmp.path(), "00");
    w.write_calibration({});
    std::vector<double> times;
    for (std::size_t i = 0; i < gt.size(); ++i) {
      w.write_scan(i, t.town.scan(gt[i]));
      times.push_back(0.4 * double(i));
    }
    w.write_times(times);
    w.write_poses(gt);  // Tr = identity: cam0 = velodyne
  }
  const std::string common = test::app_path("segmap-localize") + " --kitti " + tmp.path().string() +
                             " --sequence 00 --no-plots --set segmentation.ground_removal.enabled=false"
                             " --set segmentation.local_map.radius_m=40 --set segmentation.local_map.voxel_size_m=0.2"
                             " --set segmentation.euclidean.growing_radius_m=0.35"
                             " --set segmentation.tracks.min_segment_points=40";
  const std::string cloud = (tmp / "prior.pcd").string();
  const auto r = test::run_command(common + " --mode map-query --map-cloud " + cloud + " --out " + (tmp / "mq").string());
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  std::ifstream f(tmp / "mq/summary.yaml");
  const std::string sum{std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
  INFO(sum);
  CHECK(sum.find("\nmap_cloud_points: " + std::to_string(t.cloud.size()) + "\n") != std::string::npos);
  CHECK(sum.find("\nmap_cloud_non_finite_points: 0\n") != std::string::npos);
  CHECK(sum.find("\nmap_scans: 0\n") != std::string::npos);
  std::smatch m;
  REQUIRE(std::regex_search(sum, m, std::regex("\nmap_cloud_segments: ([0-9]+)\n")));
  CHECK(std::stol(m[1]) > 90);
  REQUIRE(std::regex_search(sum, m, std::regex("\nsegmap: \\{[^\n]*[{ ]queries: ([0-9]+),[^\n]* localized: ([0-9]+)")));
  CHECK(std::stol(m[1]) == 40);
  CHECK(std::stol(m[2]) >= 30);
  CHECK(sum.find("\nrevisit_queries: 40\n") != std::string::npos);

  const auto both = test::run_command(common + " --map-cloud " + cloud + " --map x.map --out " + (tmp / "x").string());
  CHECK(both.exit_code != 0);
  CHECK(both.output.find("--map-cloud and --map are mutually exclusive") != std::string::npos);
  const auto online = test::run_command(common + " --mode online --map-cloud " + cloud + " --out " + (tmp / "x").string());
  CHECK(online.exit_code != 0);
  CHECK(online.output.find("--map-cloud works with --mode map-query only") != std::string::npos);
  const std::string missing = (tmp / "missing.ply").string();
  const auto nofile = test::run_command(common + " --map-cloud " + missing + " --out " + (tmp / "x").string());
  CHECK(nofile.exit_code != 0);
  CHECK(nofile.output.find(missing + ": no such file") != std::string::npos);
}
