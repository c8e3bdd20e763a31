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

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "segmap/app/yaml_config.hpp"
#include "segmap/common/error.hpp"
#include "../apps/localize_config.hpp"

namespace segmap::ros_node {

using NodeRunConfig = app::LocalizeRunConfig;

/// The nodes' configuration: `config` (~config) with ~model (descriptor cnn), the ~set overrides and
/// mode online, loaded like segmap-localize's --config. `node` names the node in the labels of its
/// overrides. Throws ConfigError (one line) on a missing file, a config error, cnn without a model.
inline NodeRunConfig load_node_config(const std::string& config, const std::string& model,
                                      const std::vector<std::string>& sets, const std::string& node) {
  std::vector<app::Override> overrides;
  if (!model.empty()) overrides.push_back({"descriptor=cnn", "~model"});
  for (const std::string& o : sets) overrides.push_back({o, "~set " + o});
  overrides.push_back({"mode=online", node + " (always online)"});
  if (!std::filesystem::is_regular_file(config))
    throw ConfigError("~config '" + app::printable(config, 2000) + "': no such file");
  NodeRunConfig cfg = app::load_labelled_config<NodeRunConfig>(config, overrides);
  if (cfg.descriptor == "cnn" && model.empty()) throw ConfigError("descriptor cnn needs ~model (a TorchScript model.pt)");
  return cfg;
}

/// The describer the configuration names (the CNN of `model`, or the eigenvalue features).
inline std::unique_ptr<description::SegmentDescriber> make_node_describer(const NodeRunConfig& cfg,
                                                                          const std::string& model) {
  return cfg.descriptor == "cnn" ? description::make_cnn_describer(model, cfg.cnn)
                                 : description::make_eigen_describer(cfg.eigen);
}

}  // namespace segmap::ros_node
