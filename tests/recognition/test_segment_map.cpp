// Segment map: duplicate replacement, masking, compaction (its files: tests/localization/test_map_file.cpp).
#include <catch2/catch.hpp>

#include "segmap/common/error.hpp"
#include "segmap/recognition/segment_map.hpp"
#include "test_support.hpp"

using namespace segmap;
using namespace segmap::recognition;

TEST_CASE("segment map replaces duplicates by the newer segment", "[recognition][map]") {
  SegmentMap map(8, SegmentMapConfig{2.0, false});
  for (int i = 0; i < 10; ++i) {
    MapSegment s;
    s.id = static_cast<std::uint64_t>(i);
    s.centroid = Eigen::Vector3d(10.0 * i, 0, 0);
    s.num_points = 100;
    CHECK(map.insert(s, Eigen::VectorXf::Constant(8, float(i))).replaced == 0);
  }
  MapSegment dup;
  dup.id = 100;
  dup.centroid = Eigen::Vector3d(30.5, 0.5, 0);
  dup.num_points = 200;
  CHECK(map.insert(dup, Eigen::VectorXf::Constant(8, 3.1f)).replaced == 1);
  // A smaller piece of the same object is dropped, not swapped in.
  MapSegment piece = dup;
  piece.id = 101;
  piece.num_points = 150;
  CHECK_FALSE(map.insert(piece, Eigen::VectorXf::Constant(8, 3.2f)).inserted);
  CHECK(map.size() == 10);
  // Retrieval never returns the replaced segment 3.
  const auto r = map.knn(DescriptorMatrix::Constant(8, 1, 3.f), 2);
  REQUIRE(r[0].size() == 2);
  CHECK(map.entry(r[0][0].index).id == 100);
  for (const auto& n : r[0]) CHECK(map.entry(n.index).id != 3);
  CHECK(map.within(Eigen::Vector3d(30, 0, 0), 1.0).size() == 1);

  const auto rep = map.size_report();
  CHECK(rep.segments == 10);
  CHECK(rep.raw_point_bytes == 12u * (9 * 100 + 200));
  CHECK(rep.descriptor_bytes == 10u * (8 * 4 + 36));
}

TEST_CASE("segment map stays bounded under repeated replacement", "[recognition][map]") {
  SegmentMap map(4, SegmentMapConfig{1.0, false});
  for (int round = 0; round < 50; ++round)
    for (int i = 0; i < 100; ++i) {
      MapSegment s;
      s.id = static_cast<std::uint64_t>(round * 1000 + i);
      s.centroid = Eigen::Vector3d(5.0 * i, 0, 0.01 * round);
      s.num_points = static_cast<std::uint32_t>(100 + round);
      map.insert(s, Eigen::VectorXf::Constant(4, float(i)));
    }
  CHECK(map.size() == 100);
  CHECK(map.slots() <= 100 + 1100);
  const auto r = map.knn(DescriptorMatrix::Constant(4, 1, 42.f), 1);
  CHECK(map.entry(r[0][0].index).id == 49 * 1000 + 42);
}

TEST_CASE("segment map: the index section defaults to exact and masks replaced slots", "[recognition][map]") {
  SegmentMapConfig c{1.0, false};
  REQUIRE(c.index.type == "exact");
  SegmentMap map(4, c);
  for (int round = 0; round < 3; ++round)
    for (int i = 0; i < 20; ++i) {
      MapSegment s;
      s.id = static_cast<std::uint64_t>(round * 100 + i);
      s.centroid = Eigen::Vector3d(5.0 * i, 0, 0);
      s.num_points = static_cast<std::uint32_t>(100 + round);
      map.insert(s, Eigen::VectorXf::Constant(4, float(i + round)));
    }
  REQUIRE(map.size() == 20);
  REQUIRE(map.slots() == 60);
  CHECK_FALSE(map.index().approximate());
  CHECK(map.index().removed() == 40);
  for (std::uint32_t i = 0; i < map.slots(); ++i) CHECK(map.index().is_removed(i) == !map.alive(i));
  // Only the last round's segments come back (an exact oracle: the nearest of value 7 is round 2's i = 5).
  const auto r = map.knn(DescriptorMatrix::Constant(4, 1, 7.f), 20);
  REQUIRE(r[0].size() == 20);
  CHECK(map.entry(r[0][0].index).id == 205);
  for (const auto& n : r[0]) CHECK(map.entry(n.index).id >= 200);
  map.compact();
  CHECK(map.slots() == 20);
  CHECK(map.index().removed() == 0);
  CHECK(map.entry(map.knn(DescriptorMatrix::Constant(4, 1, 7.f), 1)[0][0].index).id == 205);
  if (!have_faiss()) {
    SegmentMapConfig f;
    f.index.type = "faiss-ivf";
    CHECK_THROWS_AS(SegmentMap(4, f), ConfigError);
    f.index.type = "auto";  // exact without FAISS
    SegmentMap a(4, f);
    for (int i = 0; i < 10; ++i) {
      MapSegment s;
      s.id = std::uint64_t(i);
      s.centroid = Eigen::Vector3d(10.0 * i, 0, 0);
      a.insert(s, Eigen::VectorXf::Constant(4, float(i)));
    }
    CHECK_FALSE(a.index().approximate());
  }
}
