#pragma once
// One description of every configuration field, written next to its default.
//
// A config struct holds its defaults as member initialisers and lists its
// fields once, in a member template `visit`:
//
//   struct LocalMapConfig {
//     double voxel_size_m = 0.1;
//     template <class V> void visit(V& v) {
//       v.field("voxel_size_m", voxel_size_m, "Side of a voxel [m].", {0.01, 10.0});
//     }
//   };
//
// Visitors then do everything else from that one list: validation (here),
// YAML reading with unknown-key detection and YAML printing (segmap/app).

#include <cmath>
#include <initializer_list>
#include <limits>
#include <sstream>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "segmap/common/error.hpp"
#include "segmap/common/input_policy.hpp"

namespace segmap::config {

/// What a YAML config file and every --set or shorthand flag must satisfy (policy::Invariant).
inline constexpr policy::Invariant kConfigInvariants[] = {
    {"config.yaml", "the file parses as YAML and is a mapping of key: value", policy::Treatment::Error,
     "YAML syntax error|must be a mapping|config file not found|cannot read config file|File does not exist|is actually a directory", "app::load_yaml_file"},
    {"config.known_key", "every key is a field of the program's config", policy::Treatment::Error,
     "unknown config key", "app::YamlReader::finish"},
    {"config.unique_key", "a key appears once in its mapping", policy::Treatment::Error, "duplicate config key",
     "app::YamlReader::finish"},
    {"config.type", "every value has its field's type (a number, an integer, true or false, one value, a mapping)",
     policy::Treatment::Error, "must be", "app::YamlReader"},
    {"config.range", "every number lies in its field's documented range (NaN never does), every choice is one of its options",
     policy::Treatment::Error, "is out of range|is not one of", "config::Validator"},
    {"config.relations", "related fields are ordered (`min_*` at most `max_*`, ...)", policy::Treatment::Error,
     "is above|must be below|is too large|puts the car off the road|needs", "config::Relations (a struct's `relations`)"},
};

/// Invariants between fields of one config struct. A struct that has them lists them in
///
///   template <class R> void relations(R& r) const { r.ordered("block_min_m", block_min_m, "block_max_m", block_max_m); }
///
/// and the Validator checks them after the fields' ranges; a breach is a ConfigError naming the key
/// that must change, so that the loader reports the file and line (or --set) that set it.
class Relations {
 public:
  explicit Relations(std::string prefix) : prefix_(std::move(prefix)) {}
  /// `lo_key` <= `hi_key`.
  template <class T>
  void ordered(const char* lo_key, T lo, const char* hi_key, T hi) const {
    if (!(lo <= hi)) {
      std::ostringstream os;
      os << "config key '" << prefix_ << lo_key << "' = ";
      put(os, lo);
      os << " is above '" << prefix_ << hi_key << "' = ";
      put(os, hi);
      os << ": it must be at most that";
      throw ConfigError(os.str());
    }
  }
  /// `ok`, else "config key '<key>' = <value> <what>".
  template <class T>
  void require(bool ok, const char* key, T value, const std::string& what) const {
    if (!ok) {
      std::ostringstream os;
      os << "config key '" << prefix_ << key << "' = ";
      put(os, value);
      os << " " << what;
      throw ConfigError(os.str());
    }
  }

 private:
  template <class T>
  static void put(std::ostream& os, const T& v) {
    if constexpr (std::is_arithmetic_v<T>) os << +v;
    else os << "'" << v << "'";
  }
  std::string prefix_;
};

template <class S, class = void>
struct has_relations : std::false_type {};
template <class S>
struct has_relations<S, std::void_t<decltype(std::declval<const S&>().relations(std::declval<Relations&>()))>>
    : std::true_type {};

/// Closed interval of valid values of a numeric field.
struct Range {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool bounded() const { return std::isfinite(lo) || std::isfinite(hi); }
  bool contains(double x) const { return x >= lo && x <= hi; }
};

/// Checks ranges and choices; throws ConfigError naming the full key.
class Validator {
 public:
  explicit Validator(std::string prefix = {}) : prefix_(std::move(prefix)) {}

  template <class T>
  void field(const char* key, T& value, const char* /*doc*/, Range range = {}) {
    if constexpr (std::is_arithmetic_v<T> && !std::is_same_v<T, bool>) {
      const double x = static_cast<double>(value);
      if (std::isnan(x) || !range.contains(x)) {
        std::ostringstream os;
        os << "config key '" << prefix_ << key << "' = " << value << " is out of range [" << range.lo
           << ", " << range.hi << "]";
        throw ConfigError(os.str());
      }
    }
  }

  void choice(const char* key, std::string& value, std::initializer_list<const char*> options,
              const char* /*doc*/) {
    for (const char* o : options)
      if (value == o) return;
    std::string msg = "config key '" + prefix_ + key + "' = '" + value + "' is not one of:";
    for (const char* o : options) msg += std::string(" ") + o;
    throw ConfigError(msg);
  }

  template <class S>
  void section(const char* key, S& sub, const char* /*doc*/) {
    Validator v(prefix_ + key + ".");
    sub.visit(v);
    v.check_relations(sub);
  }

  template <class S>
  void check_relations(const S& s) const {
    if constexpr (has_relations<S>::value) {
      Relations r(prefix_);
      s.relations(r);
    }
  }

 private:
  std::string prefix_;
};

/// Throws ConfigError when a field of `cfg` is out of its documented range.
template <class S>
void validate(const S& cfg, const std::string& prefix = {}) {
  S copy = cfg;
  Validator v(prefix);
  copy.visit(v);
  v.check_relations(copy);
}

}  // namespace segmap::config
