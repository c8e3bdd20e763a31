#include "segmap/app/yaml_config.hpp"

#include <algorithm>
#include <set>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace segmap::app {

namespace {
std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j)
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
    std::swap(prev, cur);
  }
  return prev[b.size()];
}
}  // namespace

std::string closest_key(const std::string& key, const std::vector<std::string>& valid) {
  std::string best;
  std::size_t best_d = std::string::npos;
  for (const std::string& v : valid) {
    const std::size_t d = edit_distance(key, v);
    if (d < best_d) best_d = d, best = v;
  }
  // Only suggest what looks like a typo, not an unrelated word.
  if (best_d == std::string::npos || best_d > std::max<std::size_t>(3, key.size() / 2)) return {};
  return best;
}

std::string format_double(double x) {
  if (std::isinf(x)) return x > 0 ? ".inf" : "-.inf";
  if (std::isnan(x)) return ".nan";
  char buf[40];
  for (int prec = 1; prec <= 17; ++prec) {
    std::snprintf(buf, sizeof buf, "%.*g", prec, x);
    if (std::strtod(buf, nullptr) == x) break;
  }
  std::string s = buf;
  // Plain decimals for ordinary magnitudes: 10.0 rather than 1e+01.
  if (s.find('e') != std::string::npos && std::fabs(x) >= 1e-4 && std::fabs(x) < 1e15) {
    for (int dec = 0; dec <= 17; ++dec) {
      std::snprintf(buf, sizeof buf, "%.*f", dec, x);
      if (std::strtod(buf, nullptr) == x) break;
    }
    s = buf;
  }
  // Keep it visibly a float so that it reads back as one.
  if (s.find_first_of(".eE") == std::string::npos) s += ".0";
  return s;
}

std::string quote_yaml(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

std::string yaml_where(const std::string& source, const YAML::Node& node) {
  const YAML::Mark m = node.Mark();
  if (m.line >= 0 && source.rfind("--", 0) != 0)  // a file, not a command-line flag
    return source + ": line " + std::to_string(m.line + 1);
  return source;
}

void YamlReader::finish() const {
  if (!node_ || !node_.IsMap()) return;
  std::set<std::string> seen;
  for (const auto& kv : node_) {
    const std::string key = kv.first.Scalar();
    if (!seen.insert(key).second)  // yaml-cpp keeps both entries and reads the first
      throw ConfigError(yaml_where(source_, kv.first) + ": duplicate config key '" + prefix_ + printable(key) +
                        "' (a key may appear once in a mapping)");
    if (std::find(known_.begin(), known_.end(), key) != known_.end()) continue;
    std::string msg = yaml_where(source_, kv.first) + ": unknown config key '" + prefix_ + printable(key) + "'";
    const std::string near = closest_key(key, known_);
    if (!near.empty()) msg += " (did you mean '" + prefix_ + near + "'?)";
    else {
      msg += "; valid keys here:";
      for (const auto& k : known_) msg += " " + k;
    }
    throw ConfigError(msg);
  }
}

void YamlReader::type_error(const char* key, const YAML::Node& n, const char* expected) const {
  const std::string got = n.IsScalar() ? "'" + printable(n.Scalar()) + "'" : n.IsSequence() ? "a list" : "a mapping";
  throw ConfigError(yaml_where(source_, n) + ": config key '" + prefix_ + key + "' must be " + expected +
                    ", got " + got);
}

void YamlWriter::comment(const char* doc, const config::Range& range) {
  std::string text = doc;
  if (range.bounded())
    text += " Range [" + format_double(range.lo) + ", " + format_double(range.hi) + "].";
  out_ << pad() << "# " << text << "\n";
}

YAML::Node load_yaml_file(const std::filesystem::path& path) {
  if (!std::filesystem::exists(path)) throw ConfigError(path.string() + ": config file not found");
  try {
    YAML::Node n = YAML::LoadFile(path.string());
    if (n && !n.IsNull() && !n.IsMap())
      throw ConfigError(path.string() + ": a config file must be a mapping of key: value");
    return n;
  } catch (const YAML::ParserException& e) {
    throw ConfigError(path.string() + ": line " + std::to_string(e.mark.line + 1) +
                      ": YAML syntax error: " + printable(e.msg, 200));
  } catch (const YAML::BadFile&) {
    throw ConfigError(path.string() + ": cannot read config file");
  }
}

YAML::Node override_node(const std::string& assignment, const std::string& label) {
  const std::string name = label.empty() ? "--set " + assignment : label;
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw ConfigError(name + ": expected KEY=VALUE, e.g. --set local_map.radius_m=40");
  const std::string key = assignment.substr(0, eq);
  YAML::Node value;
  try {
    value = YAML::Load(assignment.substr(eq + 1));
  } catch (const YAML::Exception& e) {
    throw ConfigError(name + ": cannot parse the value: " + e.msg);
  }
  // Build {a: {b: {c: value}}} from the dotted key, innermost first.
  std::vector<std::string> parts;
  std::size_t start = 0;
  for (;;) {
    const auto dot = key.find('.', start);
    parts.push_back(key.substr(start, dot - start));
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  YAML::Node node = value;
  for (auto it = parts.rbegin(); it != parts.rend(); ++it) {
    if (it->empty()) throw ConfigError("--set " + assignment + ": empty key component");
    YAML::Node m(YAML::NodeType::Map);
    m[*it] = node;
    node = m;
  }
  return node;
}

}  // namespace segmap::app
