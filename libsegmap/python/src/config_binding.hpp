#pragma once
// A config struct as a Python class, from its one `visit` list: built from a dict nested like the
// YAML files (or keyword arguments, or a YAML file with overrides) through the YAML loader, so that
// unknown keys, types and ranges give the same errors as the programs; read back with to_dict(),
// to_yaml() and dotted keys (cfg["localizer.knn"]).

#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "common.hpp"
#include "segmap/app/yaml_config.hpp"

namespace segmap::python {

/// A Python value (dict, list, bool, int, float, str, None) as the YAML node a file would give.
YAML::Node to_yaml_node(const py::handle& value);

/// A config struct's fields as a nested dict.
class DictWriter {
 public:
  template <class T>
  void field(const char* key, T& value, const char* /*doc*/, config::Range /*range*/ = {}) {
    out[key] = py::cast(value);
  }
  void choice(const char* key, std::string& value, std::initializer_list<const char*> /*options*/, const char* /*doc*/) {
    out[key] = py::str(value);
  }
  template <class S>
  void section(const char* key, S& sub, const char* /*doc*/) {
    DictWriter w;
    sub.visit(w);
    out[key] = w.out;
  }
  py::dict out;
};

/// Every field's full key and its doc string (and range), for help().
class DocWriter {
 public:
  template <class T>
  void field(const char* key, T& /*value*/, const char* doc, config::Range range = {}) {
    std::string line = "  " + prefix + key + ": " + doc;
    if (range.bounded()) line += " [" + app::format_double(range.lo) + ", " + app::format_double(range.hi) + "]";
    out += line + "\n";
  }
  void choice(const char* key, std::string& value, std::initializer_list<const char*> options, const char* doc) {
    std::string d = std::string(doc) + " One of:";
    for (const char* o : options) d += std::string(" ") + o;
    field(key, value, d.c_str());
  }
  template <class S>
  void section(const char* key, S& sub, const char* /*doc*/) {
    DocWriter w;
    w.prefix = prefix + key + ".";
    sub.visit(w);
    out += w.out;
  }
  std::string prefix, out;
};

/// `cfg` with the mapping `node` applied and validated; errors name `source` (and the key).
template <class S>
S apply_validated(const S& cfg, const YAML::Node& node, const std::string& source) {
  S out = cfg;
  std::vector<std::pair<std::string, std::string>> assigned;
  app::apply_yaml(node, out, source, &assigned);
  app::validate_assigned(out, assigned);
  return out;
}

template <class S>
py::dict to_dict(const S& cfg) {
  S copy = cfg;
  DictWriter w;
  copy.visit(w);
  return w.out;
}

/// {"a": {"b": value}} for "a.b".
inline YAML::Node nested_node(const std::string& dotted, const py::handle& value) {
  YAML::Node leaf = to_yaml_node(value);
  std::string rest = dotted;
  std::vector<std::string> parts;
  for (std::size_t p; (p = rest.find('.')) != std::string::npos; rest = rest.substr(p + 1)) parts.push_back(rest.substr(0, p));
  parts.push_back(rest);
  for (auto it = parts.rbegin(); it != parts.rend(); ++it) {
    YAML::Node m(YAML::NodeType::Map);
    m[*it] = leaf;
    leaf = m;
  }
  return leaf;
}

template <class S>
py::class_<S> bind_config(py::module_& m, const char* name, const char* what) {
  S defaults;
  DocWriter docs;
  defaults.visit(docs);
  const std::string doc = std::string(what) +
                          "\n\nBuilt from defaults, then `values` (a dict nested like the YAML files), then keyword "
                          "arguments; validated like a config file (segmap.ConfigError on an unknown key, a wrong "
                          "type or a value out of range). Fields:\n" + docs.out;
  py::class_<S> c(m, name, doc.c_str());
  c.def(py::init([](const py::object& values, const py::kwargs& kwargs) {
          S cfg;
          if (!values.is_none()) {
            if (!py::isinstance<py::dict>(values))
              throw py::type_error("values: expected a dict nested like the YAML file, got a " +
                                   std::string(py::str(py::type::of(values).attr("__name__"))));
            cfg = apply_validated(cfg, to_yaml_node(values), "values");
          }
          if (kwargs.size() > 0) cfg = apply_validated(cfg, to_yaml_node(kwargs), "keyword arguments");
          if (values.is_none() && kwargs.size() == 0) config::validate(cfg);
          return cfg;
        }),
        py::arg("values") = py::none(), "Defaults, then `values`, then keyword arguments (see the class doc).");
  c.def_static(
      "from_yaml",
      [](const std::string& path, const std::vector<std::string>& overrides) {
        return app::load_config<S>(path, overrides);
      },
      py::arg("path"), py::arg("overrides") = std::vector<std::string>{},
      "Defaults, then the YAML file, then each 'key.sub=value' override in order (as --config and --set do).");
  c.def("to_dict", [](const S& cfg) { return to_dict(cfg); }, "Every field as a nested dict.");
  c.def("to_yaml", [](const S& cfg) { return app::to_yaml(cfg); },
        "Commented YAML that from_yaml reads back (what --print-config prints).");
  c.def(
      "__getitem__",
      [](const S& cfg, const std::string& key) -> py::object {
        py::object node = to_dict(cfg);
        std::string rest = key;
        while (true) {
          const std::size_t p = rest.find('.');
          const std::string part = rest.substr(0, p);
          py::dict d = py::reinterpret_borrow<py::dict>(node);
          if (!d.contains(part)) throw py::key_error("unknown config key '" + key + "'");
          node = d[part.c_str()];
          if (p == std::string::npos) return node;
          if (!py::isinstance<py::dict>(node)) throw py::key_error("unknown config key '" + key + "'");
          rest = rest.substr(p + 1);
        }
      },
      py::arg("key"), "A field by its dotted key, e.g. cfg['localizer.knn'].");
  c.def(
      "__setitem__",
      [](S& cfg, const std::string& key, const py::object& value) {
        cfg = apply_validated(cfg, nested_node(key, value), "cfg['" + key + "']");
      },
      py::arg("key"), py::arg("value"), "Sets a field by its dotted key, validated.");
  c.def("replace",
        [](const S& cfg, const py::dict& values) { return apply_validated(cfg, to_yaml_node(values), "values"); },
        py::arg("values"), "A copy with `values` (a nested dict) applied, validated.");
  c.def("__eq__", [](const S& a, const S& b) { return app::to_yaml(a) == app::to_yaml(b); });
  c.def("__repr__", [name](const S& cfg) { return std::string("segmap.") + name + "(" + std::string(py::repr(to_dict(cfg))) + ")"; });
  c.def(py::pickle([](const S& cfg) { return app::to_yaml(cfg); },
                   [](const std::string& yaml) { return apply_validated(S{}, YAML::Load(yaml), "pickle"); }));
  return c;
}

}  // namespace segmap::python
