// PLY/PCD export, read back with PCL's readers (an independent implementation of the formats).

#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>

#include <catch2/catch.hpp>

#include "segmap/common/error.hpp"
#include "segmap/io/cloud_export.hpp"
#include "test_support.hpp"

using namespace segmap;
using namespace segmap::io;

namespace {
std::vector<ExportSegment> two_segments() {
  return {{3, {{1.f, 2.f, 3.f}, {1.5f, 2.f, 3.f}}}, {8, {{-4.f, 0.25f, 10.f}}}};
}
}  // namespace

TEST_CASE("segment colours are stable, distinct and never black", "[segmentation][export]") {
  CHECK(segment_color(5) == segment_color(5));
  int distinct = 0;
  for (std::uint32_t id = 1; id < 50; ++id) {
    const auto c = segment_color(id), d = segment_color(id + 1);
    CHECK(c[0] + c[1] + c[2] > 60);
    distinct += c != d;
  }
  CHECK(distinct == 49);
}

TEST_CASE("segments export to PLY and PCD that PCL reads back", "[segmentation][export]") {
  test::TempDir dir("segmap-export");
  const auto segs = two_segments();
  write_segments(dir / "s.ply", segs);
  write_segments(dir / "s.PCD", segs);

  pcl::PointCloud<pcl::PointXYZRGB> ply;
  REQUIRE(pcl::io::loadPLYFile((dir / "s.ply").string(), ply) == 0);
  REQUIRE(ply.size() == 3);
  CHECK(ply[1].x == 1.5f);
  CHECK(ply[2].z == 10.f);
  const auto c3 = segment_color(3);
  CHECK(ply[0].r == c3[0]);
  CHECK(ply[0].g == c3[1]);
  CHECK(ply[0].b == c3[2]);

  pcl::PointCloud<pcl::PointXYZRGBL> pcd;
  REQUIRE(pcl::io::loadPCDFile((dir / "s.PCD").string(), pcd) == 0);
  REQUIRE(pcd.size() == 3);
  CHECK(pcd[0].label == 3);
  CHECK(pcd[2].label == 8);
  CHECK(pcd[2].y == 0.25f);
  const auto c8 = segment_color(8);
  CHECK(pcd[2].r == c8[0]);
  CHECK(pcd[2].g == c8[1]);
  CHECK(pcd[2].b == c8[2]);

  CHECK_THROWS_AS(write_segments(dir / "s.xyz", segs), ConfigError);
}
