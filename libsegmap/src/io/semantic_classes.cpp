#include "segmap/io/semantic_classes.hpp"

#include <map>

namespace segmap {

namespace {
struct Entry {
  std::uint16_t id;
  const char* name;
  SegmentClass cls;
  bool ground;
};
// SemanticKITTI's semantic-kitti.yaml ids; vehicles are every kind of vehicle, with or
// without a rider, parked or moving (the paper removes them because they move).
constexpr Entry kTable[] = {
    {0, "unlabeled", SegmentClass::kOther, false},
    {1, "outlier", SegmentClass::kOther, false},
    {10, "car", SegmentClass::kVehicle, false},
    {11, "bicycle", SegmentClass::kVehicle, false},
    {13, "bus", SegmentClass::kVehicle, false},
    {15, "motorcycle", SegmentClass::kVehicle, false},
    {16, "on-rails", SegmentClass::kVehicle, false},
    {18, "truck", SegmentClass::kVehicle, false},
    {20, "other-vehicle", SegmentClass::kVehicle, false},
    {30, "person", SegmentClass::kOther, false},
    {31, "bicyclist", SegmentClass::kVehicle, false},
    {32, "motorcyclist", SegmentClass::kVehicle, false},
    {40, "road", SegmentClass::kOther, true},
    {44, "parking", SegmentClass::kOther, true},
    {48, "sidewalk", SegmentClass::kOther, true},
    {49, "other-ground", SegmentClass::kOther, true},
    {50, "building", SegmentClass::kBuilding, false},
    {51, "fence", SegmentClass::kOther, false},
    {52, "other-structure", SegmentClass::kOther, false},
    {60, "lane-marking", SegmentClass::kOther, true},
    {70, "vegetation", SegmentClass::kOther, false},
    {71, "trunk", SegmentClass::kOther, false},
    {72, "terrain", SegmentClass::kOther, true},
    {80, "pole", SegmentClass::kOther, false},
    {81, "traffic-sign", SegmentClass::kOther, false},
    {99, "other-object", SegmentClass::kOther, false},
    {252, "moving-car", SegmentClass::kVehicle, false},
    {253, "moving-bicyclist", SegmentClass::kVehicle, false},
    {254, "moving-person", SegmentClass::kOther, false},
    {255, "moving-motorcyclist", SegmentClass::kVehicle, false},
    {256, "moving-on-rails", SegmentClass::kVehicle, false},
    {257, "moving-bus", SegmentClass::kVehicle, false},
    {258, "moving-truck", SegmentClass::kVehicle, false},
    {259, "moving-other-vehicle", SegmentClass::kVehicle, false},
};

const Entry* find(std::uint16_t id) {
  for (const Entry& e : kTable)
    if (e.id == id) return &e;
  return nullptr;
}
}  // namespace

int majority_semantic_id(const std::vector<PointLabel>& labels) {
  if (labels.empty()) return -1;
  std::map<std::uint16_t, std::size_t> votes;
  for (const PointLabel& l : labels) ++votes[l.semantic];
  auto best = votes.begin();
  for (auto it = votes.begin(); it != votes.end(); ++it)
    if (it->second > best->second) best = it;
  return best->first;
}

SegmentClass segment_class_of(std::uint16_t id) {
  const Entry* e = find(id);
  return e ? e->cls : SegmentClass::kOther;
}

bool is_ground(std::uint16_t id) {
  const Entry* e = find(id);
  return e && e->ground;
}

bool is_moving(std::uint16_t id) { return id >= 252 && id <= 259; }

std::string semantic_name(std::uint16_t id) {
  const Entry* e = find(id);
  return e ? e->name : "unknown-" + std::to_string(id);
}

const char* segment_class_name(SegmentClass c) {
  switch (c) {
    case SegmentClass::kVehicle: return "vehicle";
    case SegmentClass::kBuilding: return "building";
    case SegmentClass::kOther: break;
  }
  return "other";
}

std::string segment_class_label(int semantic_class) {
  if (semantic_class == -1) return "unknown";
  if (semantic_class >= 0 && semantic_class <= 2) return segment_class_name(static_cast<SegmentClass>(semantic_class));
  return "class " + std::to_string(semantic_class);
}

std::array<std::uint8_t, 3> segment_class_colour(int semantic_class) {
  switch (semantic_class) {
    case 0: return {110, 190, 90};   // other: green (vegetation, poles, signs)
    case 1: return {220, 60, 50};    // vehicle: red
    case 2: return {90, 130, 220};   // building: blue
    default: return {170, 170, 170};
  }
}

}  // namespace segmap
