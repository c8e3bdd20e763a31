#pragma once
// segmap_node's configuration file: segmap-localize's (app::LocalizeRunConfig, libsegmap/apps/localize_config.hpp),
// read by the same loader, app::load_labelled_config, so that an unknown key, a wrong type or a value out of
// range is an error naming the file and line, and every config of configs/localize/ works for both.
//
// What the node uses: the system's keys (mode is forced to online), odometry (with ~odometry lidar),
// scan_stride, max_scans, export_map (keeps the map's points: ~map_cloud, and the same map as
// segmap-localize, whose ICP refinement uses them), reconstruction_threshold (~map_reconstruction),
// descriptor, eigen, cnn. Read and not used (offline only): mesh_max_triangles, scan_context, evaluation,
// map_cloud, multi_robot, viewer.

#include "../apps/localize_config.hpp"

namespace segmap::ros_node {

using NodeRunConfig = app::LocalizeRunConfig;

}  // namespace segmap::ros_node
