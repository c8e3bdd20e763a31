#include "segmap/common/allocator.hpp"

#include <mutex>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace segmap {

bool tune_allocator_for_tensors() {
#if defined(__GLIBC__)
  static std::once_flag once;
  static bool ok = false;
  std::call_once(once, [] {
    ok = mallopt(M_MMAP_MAX, 0) == 1;
    ok = (mallopt(M_TRIM_THRESHOLD, 1 << 30) == 1) && ok;
    ok = (mallopt(M_TOP_PAD, 256 << 20) == 1) && ok;
  });
  return ok;
#else
  return false;
#endif
}

}  // namespace segmap
