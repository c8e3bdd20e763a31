#pragma once
// segmap-localize's map export (online mode): output::export_corrected_map and its summary.yaml lines.

#include <string>

#include "segmap/output/map_export.hpp"

namespace segmap::app {

/// summary.yaml's lines of a map export (`map_export: {...}`) and of the map's size against its raw points.
std::string map_export_yaml(const output::MapExportReport& report, const recognition::SegmentMap& map);

}  // namespace segmap::app
