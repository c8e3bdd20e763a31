#pragma once
// YAML <-> config structs, at the edge (apps only; the library never sees YAML).
//
// Every config struct lists its fields once in `visit` (see segmap/config/fields.hpp).
// Here that list is read from YAML (unknown keys are errors with a suggestion, types are
// checked, ranges validated) and printed back as YAML that can be fed in again.

#include <filesystem>
#include <set>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "segmap/common/error.hpp"
#include "segmap/common/printable.hpp"
#include "segmap/config/fields.hpp"

namespace segmap::app {

/// The valid key nearest to `key` by edit distance, or "" when none is close.
std::string closest_key(const std::string& key, const std::vector<std::string>& valid);
/// Shortest decimal text that reads back to the same double.
std::string format_double(double x);
/// YAML double-quoted string.
std::string quote_yaml(const std::string& s);
/// "file: line N" for a node that has a position, else "file".
std::string yaml_where(const std::string& source, const YAML::Node& node);
/// Keys and values echoed from a config file can be anything: segmap::printable escapes them.
using segmap::printable;

/// Reads fields of a config struct from a YAML mapping.
class YamlReader {
 public:
  /// `assigned`, when given, collects (full key, "file: line N" or the --set) of every field read.
  YamlReader(YAML::Node node, std::string source, std::string prefix = {},
             std::vector<std::pair<std::string, std::string>>* assigned = nullptr)
      : node_(std::move(node)), source_(std::move(source)), prefix_(std::move(prefix)), assigned_(assigned) {
    if (node_ && !node_.IsNull() && !node_.IsMap())
      throw ConfigError(yaml_where(source_, node_) + ": '" + (prefix_.empty() ? "top level" : prefix_.substr(0, prefix_.size() - 1)) +
                        "' must be a mapping of key: value");
  }

  template <class T>
  void field(const char* key, T& value, const char* /*doc*/, config::Range /*range*/ = {}) {
    known_.push_back(key);
    if (!has(key)) return;
    const YAML::Node n = node_[key];
    if (!n.IsScalar()) type_error(key, n, "a single value");
    if (assigned_) assigned_->push_back({prefix_ + key, yaml_where(source_, n)});
    try {
      if constexpr (std::is_same_v<T, std::string>) {
        value = n.Scalar();
      } else if constexpr (std::is_same_v<T, bool>) {
        value = n.as<bool>();
      } else if constexpr (std::is_integral_v<T>) {
        const std::string& s = n.Scalar();
        if constexpr (std::is_unsigned_v<T>)
          if (!s.empty() && s[0] == '-') type_error(key, n, "a non-negative integer");
        value = n.as<T>();
      } else {
        value = n.as<T>();
      }
    } catch (const YAML::BadConversion&) {
      if constexpr (std::is_same_v<T, bool>) type_error(key, n, "true or false");
      else if constexpr (std::is_integral_v<T>) type_error(key, n, "an integer");
      else type_error(key, n, "a number");
    }
  }

  void choice(const char* key, std::string& value, std::initializer_list<const char*> /*options*/,
              const char* doc) {
    field(key, value, doc);
  }

  template <class S>
  void section(const char* key, S& sub, const char* /*doc*/) {
    known_.push_back(key);
    if (!has(key)) return;
    YamlReader r(node_[key], source_, prefix_ + key + ".", assigned_);
    sub.visit(r);
    r.finish();
  }

  /// Throws on keys of this mapping that no field claimed.
  void finish() const;

 private:
  bool has(const char* key) const { return node_ && node_.IsMap() && node_[key]; }
  [[noreturn]] void type_error(const char* key, const YAML::Node& n, const char* expected) const;

  YAML::Node node_;
  std::string source_, prefix_;
  std::vector<std::string> known_;
  std::vector<std::pair<std::string, std::string>>* assigned_;
};

/// Prints a config struct as commented YAML.
class YamlWriter {
 public:
  explicit YamlWriter(int indent = 0) : indent_(indent) {}

  template <class T>
  void field(const char* key, T& value, const char* doc, config::Range range = {}) {
    comment(doc, range);
    out_ << pad() << key << ": ";
    if constexpr (std::is_same_v<T, std::string>) out_ << quote_yaml(value);
    else if constexpr (std::is_same_v<T, bool>) out_ << (value ? "true" : "false");
    else if constexpr (std::is_integral_v<T>) out_ << +value;
    else out_ << format_double(static_cast<double>(value));
    out_ << "\n";
  }

  void choice(const char* key, std::string& value, std::initializer_list<const char*> options,
              const char* doc) {
    std::string d = std::string(doc) + " One of:";
    for (const char* o : options) d += std::string(" ") + o;
    field(key, value, d.c_str());
  }

  template <class S>
  void section(const char* key, S& sub, const char* doc) {
    comment(doc, {});
    out_ << pad() << key << ":\n";
    YamlWriter w(indent_ + 2);
    sub.visit(w);
    out_ << w.str();
  }

  std::string str() const { return out_.str(); }

 private:
  void comment(const char* doc, const config::Range& range);
  std::string pad() const { return std::string(static_cast<std::size_t>(indent_), ' '); }
  int indent_;
  std::ostringstream out_;
};

/// Applies the YAML mapping `root` onto `cfg` (keys absent keep their value).
template <class S>
void apply_yaml(const YAML::Node& root, S& cfg, const std::string& source,
                std::vector<std::pair<std::string, std::string>>* assigned = nullptr) {
  YamlReader r(root, source, {}, assigned);
  cfg.visit(r);
  r.finish();
}

template <class S>
std::string to_yaml(const S& cfg) {
  S copy = cfg;
  YamlWriter w;
  copy.visit(w);
  return w.str();
}

/// Parses a YAML file; throws ConfigError naming the file (and line) on any problem.
YAML::Node load_yaml_file(const std::filesystem::path& path);
/// Turns "a.b.c=value" into the mapping {a: {b: {c: value}}}; throws on a missing '=', naming
/// `label` (default "--set a.b.c=value").
YAML::Node override_node(const std::string& assignment, const std::string& label = {});

/// One "key=value" assignment and what to call it in messages ("--set key=value", "--epochs 3").
struct Override {
  std::string assignment, source;
};

/// Defaults, then the file (if any), then each override in order; validated. A value out of range is
/// reported against whatever set it last (the file and line, or the override), not the last override.
template <class S>
void validate_assigned(const S& cfg, const std::vector<std::pair<std::string, std::string>>& assigned);

template <class S>
S load_labelled_config(const std::string& file, const std::vector<Override>& overrides) {
  S cfg;
  std::vector<std::pair<std::string, std::string>> assigned;  // (key, where), in order of assignment
  if (!file.empty()) apply_yaml(load_yaml_file(file), cfg, file, &assigned);
  for (const Override& o : overrides) apply_yaml(override_node(o.assignment, o.source), cfg, o.source, &assigned);
  validate_assigned(cfg, assigned);
  return cfg;
}

/// config::validate, its error prefixed by where the offending key was set last (`assigned`: (full key,
/// "file: line N" or the --set), as apply_yaml collects them), else "defaults".
template <class S>
void validate_assigned(const S& cfg, const std::vector<std::pair<std::string, std::string>>& assigned) {
  try {
    config::validate(cfg);
  } catch (const ConfigError& e) {
    const std::string msg = e.what(), lead = "config key '";
    std::string where = "defaults";
    if (msg.rfind(lead, 0) == 0) {
      const std::string key = msg.substr(lead.size(), msg.find('\'', lead.size()) - lead.size());
      for (const auto& [k, w] : assigned)
        if (k == key) where = w;
    }
    throw ConfigError(where + ": " + printable(msg, 1000));
  }
}

/// The same with plain "key=value" strings, each called "--set key=value".
template <class S>
S load_config(const std::string& file, const std::vector<std::string>& overrides = {}) {
  std::vector<Override> labelled;
  for (const std::string& o : overrides) labelled.push_back({o, "--set " + o});
  return load_labelled_config<S>(file, labelled);
}

}  // namespace segmap::app
