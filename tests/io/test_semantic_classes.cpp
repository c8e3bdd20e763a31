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
