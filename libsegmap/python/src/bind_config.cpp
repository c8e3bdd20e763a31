// The config structs as Python classes (config_binding.hpp).

#include <cmath>

#include "config_binding.hpp"
#include "localize_config.hpp"
#include "segmap/description/cnn_descriptor.hpp"
#include "segmap/description/segment_describer.hpp"
#include "segmap/io/kitti.hpp"
#include "segmap/localization/segmap_system.hpp"
#include "segmap/odometry/lidar_odometry.hpp"

namespace segmap::python {

YAML::Node to_yaml_node(const py::handle& value) {
  if (value.is_none()) return YAML::Node(YAML::NodeType::Null);
  if (py::isinstance<py::bool_>(value)) return YAML::Node(value.cast<bool>() ? "true" : "false");
  if (py::isinstance<py::int_>(value)) return YAML::Node(std::string(py::str(value)));
  if (py::isinstance<py::float_>(value)) {
    const double x = value.cast<double>();
    if (std::isnan(x)) return YAML::Node(".nan");
    if (std::isinf(x)) return YAML::Node(x > 0 ? ".inf" : "-.inf");
    return YAML::Node(app::format_double(x));
  }
  if (py::isinstance<py::str>(value)) return YAML::Node(value.cast<std::string>());
  if (py::isinstance<py::dict>(value)) {
    YAML::Node m(YAML::NodeType::Map);
    for (const auto& kv : py::reinterpret_borrow<py::dict>(value)) {
      if (!py::isinstance<py::str>(kv.first))
        throw ConfigError("config keys are strings, got " + std::string(py::repr(kv.first)));
      m[kv.first.cast<std::string>()] = to_yaml_node(kv.second);
    }
    return m;
  }
  if (py::isinstance<py::list>(value) || py::isinstance<py::tuple>(value)) {
    YAML::Node s(YAML::NodeType::Sequence);
    for (const auto& item : value) s.push_back(to_yaml_node(item));
    return s;
  }
  // NumPy scalars and anything else with a number's str(): as the text a file would hold.
  if (py::hasattr(value, "item")) return to_yaml_node(value.attr("item")());
  throw ConfigError("a config value must be a dict, list, bool, int, float, str or None, got a " +
                    std::string(py::str(py::type::of(value).attr("__name__"))));
}

void bind_configs(py::module_& m) {
  bind_config<io::KittiReaderConfig>(m, "ReaderConfig", "Options of the sequence readers (io::KittiReaderConfig).");
  bind_config<segmentation::SegmentationPipelineConfig>(
      m, "SegmentationConfig", "The segmentation pipeline: local map, ground removal, segmenter, tracks.");
  bind_config<description::EigenDescriberConfig>(m, "EigenDescriberConfig", "The eigenvalue-feature descriptor.");
  bind_config<description::CnnDescriberConfig>(m, "CnnDescriberConfig", "The TorchScript CNN descriptor.");
  bind_config<recognition::SegmentMapConfig>(m, "SegmentMapConfig", "The segment map: duplicates, storage, index.");
  bind_config<localization::LocalizerConfig>(m, "LocalizerConfig", "Retrieval, geometric verification and ICP.");
  auto sys = bind_config<localization::SegMapSystemConfig>(
      m, "SystemConfig", "The online system (SegMapSystem): mode, segmentation, localizer, map, loop closure, pose graph.");
  sys.def_property_readonly("segmentation", [](const localization::SegMapSystemConfig& c) { return c.segmentation; },
                            "The SegmentationConfig part (a copy).");
  sys.def_property_readonly("localizer", [](const localization::SegMapSystemConfig& c) { return c.localizer; },
                            "The LocalizerConfig part (a copy).");
  sys.def_property_readonly("map", [](const localization::SegMapSystemConfig& c) { return c.map; },
                            "The SegmentMapConfig part (a copy).");
  bind_config<odometry::LidarOdometryConfig>(m, "OdometryConfig", "The LiDAR odometry (docs/odometry.md).");
  bind_config<localization::QueryEvaluationConfig>(m, "QueryEvaluationConfig",
                                                   "How map-query localizations are scored (revisits, correctness).");
  auto c = bind_config<app::LocalizeRunConfig>(
      m, "LocalizeConfig",
      "segmap-localize's whole configuration file (configs/localize/*.yaml, --print-config): the system's keys at the "
      "top level, and the descriptor, odometry, evaluation and export sections.");
  c.def_property_readonly("system", [](const app::LocalizeRunConfig& cfg) { return cfg.system; },
                          "The SystemConfig part (a copy).");
  c.def_property_readonly("segmentation", [](const app::LocalizeRunConfig& cfg) { return cfg.system.segmentation; },
                          "The SegmentationConfig part (a copy).");
  c.def_property_readonly("localizer", [](const app::LocalizeRunConfig& cfg) { return cfg.system.localizer; },
                          "The LocalizerConfig part (a copy).");
  c.def_property_readonly("map", [](const app::LocalizeRunConfig& cfg) { return cfg.system.map; },
                          "The SegmentMapConfig part (a copy).");
  c.def_property_readonly("odometry", [](const app::LocalizeRunConfig& cfg) { return cfg.odometry; },
                          "The OdometryConfig part (a copy).");
  c.def_property_readonly("eigen", [](const app::LocalizeRunConfig& cfg) { return cfg.eigen; },
                          "The EigenDescriberConfig part (a copy).");
  c.def_property_readonly("cnn", [](const app::LocalizeRunConfig& cfg) { return cfg.cnn; },
                          "The CnnDescriberConfig part (a copy).");
  c.def_property_readonly("evaluation", [](const app::LocalizeRunConfig& cfg) { return cfg.evaluation; },
                          "The QueryEvaluationConfig part (a copy).");
  c.def_property_readonly("scan_stride", [](const app::LocalizeRunConfig& cfg) { return cfg.scan_stride; });
  c.def_property_readonly("max_scans", [](const app::LocalizeRunConfig& cfg) { return cfg.max_scans; });
  c.def_property_readonly("descriptor", [](const app::LocalizeRunConfig& cfg) { return cfg.descriptor; });
}

}  // namespace segmap::python
