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
#include <vector>

#include "segmap/common/error.hpp"

namespace segmap::config {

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
  }

 private:
  std::string prefix_;
};

/// Throws ConfigError when a field of `cfg` is out of its documented range.
template <class S>
void validate(const S& cfg) {
  S copy = cfg;
  Validator v;
  copy.visit(v);
}

}  // namespace segmap::config
