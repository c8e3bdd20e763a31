#include <catch2/catch.hpp>

#include "segmap/common/types.hpp"
#include "segmap/io/semantic_classes.hpp"

using namespace segmap;

TEST_CASE("SemanticKITTI ids map onto vehicle / building / other and ground", "[io]") {
  for (std::uint16_t id : {10, 11, 13, 15, 16, 18, 20, 252, 256, 257, 258, 259})
    CHECK(segment_class_of(id) == SegmentClass::kVehicle);
  CHECK(segment_class_of(50) == SegmentClass::kBuilding);
  for (std::uint16_t id : {0, 30, 40, 51, 70, 71, 80, 81, 99, 254, 1234})
    CHECK(segment_class_of(id) == SegmentClass::kOther);
  for (std::uint16_t id : {40, 44, 48, 49, 60, 72}) CHECK(is_ground(id));
  for (std::uint16_t id : {0, 10, 50, 51, 70, 71, 80}) CHECK_FALSE(is_ground(id));
  CHECK(is_moving(252));
  CHECK_FALSE(is_moving(10));
  CHECK(semantic_name(81) == "traffic-sign");
  CHECK(semantic_name(7) == "unknown-7");
  CHECK(std::string(segment_class_name(SegmentClass::kVehicle)) == "vehicle");
  CHECK(PointLabel::decode(PointLabel{10, 77}.encode()).instance == 77);
  CHECK(PointLabel::decode(0x00050032u).semantic == 50);
  CHECK(PointLabel::decode(0x00050032u).instance == 5);
}

TEST_CASE("majority_semantic_id: the most frequent id, the smallest on a tie, -1 without labels", "[io]") {
  CHECK(majority_semantic_id({}) == -1);
  CHECK(majority_semantic_id({{50, 3}}) == 50);
  CHECK(majority_semantic_id({{50, 0}, {10, 1}, {10, 2}, {70, 0}}) == 10);  // instances do not split a vote
  CHECK(majority_semantic_id({{70, 0}, {50, 0}, {50, 0}, {70, 0}}) == 50);  // tie: the smaller id
  // Against counting every candidate id over the whole list, on random labels.
  std::uint32_t state = 12345;
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<PointLabel> labels;
    const int n = 1 + trial % 37;
    for (int i = 0; i < n; ++i) {
      state = state * 1664525u + 1013904223u;
      labels.push_back({static_cast<std::uint16_t>((state >> 16) % 6 * 10), static_cast<std::uint16_t>(i)});
    }
    int want = -1;
    std::size_t want_count = 0;
    for (int id = 0; id <= 65535; id += 10) {
      std::size_t c = 0;
      for (const auto& l : labels) c += l.semantic == id;
      if (c > want_count) want = id, want_count = c;
      if (id > 100) break;
    }
    CHECK(majority_semantic_id(labels) == want);
  }
}
