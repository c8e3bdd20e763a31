#pragma once
// SemanticKITTI semantic ids and the paper's three classes.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "segmap/common/types.hpp"

namespace segmap {

/// The semantic classes of the SegMap paper (Section 5.5): the head predicts these.
enum class SegmentClass : std::uint8_t { kOther = 0, kVehicle = 1, kBuilding = 2 };

/// SemanticKITTI ids that we name in code (the full table is in semantic_classes.cpp).
namespace semantic_id {
constexpr std::uint16_t kUnlabeled = 0, kOutlier = 1, kCar = 10, kBicycle = 11, kBus = 13,
                        kMotorcycle = 15, kOnRails = 16, kTruck = 18, kOtherVehicle = 20,
                        kPerson = 30, kBicyclist = 31, kMotorcyclist = 32, kRoad = 40,
                        kParking = 44, kSidewalk = 48, kOtherGround = 49, kBuilding = 50,
                        kFence = 51, kOtherStructure = 52, kLaneMarking = 60, kVegetation = 70,
                        kTrunk = 71, kTerrain = 72, kPole = 80, kTrafficSign = 81,
                        kOtherObject = 99, kMovingCar = 252;
}  // namespace semantic_id

/// Vehicle (car, truck, bus, bicycle, ..., moving or parked), building, or other.
SegmentClass segment_class_of(std::uint16_t semantic_id);
/// The most frequent semantic id of `labels` (the smallest of the most frequent on a tie), or -1
/// when there is none: the semantic id of a segment or observation.
int majority_semantic_id(const std::vector<PointLabel>& labels);
/// Road, parking, sidewalk, other-ground, lane marking and terrain.
bool is_ground(std::uint16_t semantic_id);
/// SemanticKITTI's "moving-*" ids (252..259).
bool is_moving(std::uint16_t semantic_id);
/// SemanticKITTI's name of an id ("car", "building", ...), or "unknown-<id>".
std::string semantic_name(std::uint16_t semantic_id);
/// "other", "vehicle", "building".
const char* segment_class_name(SegmentClass c);
/// A segment's class as maps store it (-1 unknown, else a SegmentClass): "unknown", its name, or "class N".
std::string segment_class_label(int semantic_class);
/// Colour of a segment's class in exported clouds and the viewer: other green, vehicle red, building blue,
/// unknown (or any other value) grey.
std::array<std::uint8_t, 3> segment_class_colour(int semantic_class);

}  // namespace segmap
