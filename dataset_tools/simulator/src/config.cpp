// The config checks of the simulator: every field's range and SimConfig::relations.

#include "segmap/common/error.hpp"
#include "segmap/sim/config.hpp"

namespace segmap::sim {

void check(const SimConfig& c) { config::validate(c); }

}  // namespace segmap::sim
