// The libFuzzer entry point of one target (SEGMAP_FUZZ_TARGET, set per executable by
// tests/fuzz/libfuzzer/CMakeLists.txt). Run through scripts/fuzz.sh.

#include <cstdio>
#include <cstdlib>

#include "fuzz_targets.hpp"

#ifndef SEGMAP_FUZZ_TARGET
#error "SEGMAP_FUZZ_TARGET names the target"
#endif

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const segmap::fuzz::Target* target = [] {
    const segmap::fuzz::Target* t = segmap::fuzz::find_target(SEGMAP_FUZZ_TARGET);
    if (!t) {
      std::fprintf(stderr, "segmap-fuzz: no target '%s'\n", SEGMAP_FUZZ_TARGET);
      std::exit(2);
    }
    return t;
  }();
  target->run(data, size);
  return 0;
}
