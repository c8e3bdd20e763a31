// The process-level conditions the CNN's speed depends on (docs/benchmarks.md, "Trainer"):
// LibTorch's BLAS calls reach OpenBLAS, not the ATLAS that Debian's Ceres drags in, and the
// allocator keeps large tensors off mmap once tuned.

#include "torch_catch.hpp"  // first: see there

#include <dlfcn.h>
#include <malloc.h>

#include <cstdlib>
#include <string>

#include "segmap/common/allocator.hpp"

TEST_CASE("sgemm_ binds to OpenBLAS, not ATLAS, in a program with libsegmap and LibTorch", "[trainer][runtime]") {
  // Touch LibTorch so that it is loaded and its GEMM is reachable.
  const at::Tensor a = at::ones({4, 4});
  CHECK(at::mm(a, a).sum().item<float>() == 64.f);
  void* sym = dlsym(RTLD_DEFAULT, "sgemm_");
  REQUIRE(sym != nullptr);
  Dl_info info{};
  REQUIRE(dladdr(sym, &info) != 0);
  const std::string lib = info.dli_fname ? info.dli_fname : "";
  INFO("sgemm_ resolves to " << lib);
  CHECK(lib.find("f77blas") == std::string::npos);
  CHECK(lib.find("atlas") == std::string::npos);
  // The same symbol is what OpenBLAS exports (it also defines openblas_get_num_threads).
  void* handle = dlopen(lib.c_str(), RTLD_NOW | RTLD_NOLOAD);
  REQUIRE(handle != nullptr);
  CHECK(dlsym(handle, "openblas_get_num_threads") != nullptr);
  dlclose(handle);
}

TEST_CASE("after tune_allocator_for_tensors large blocks come from the heap, not from mmap", "[trainer][runtime]") {
#if defined(__GLIBC__)
  REQUIRE(segmap::tune_allocator_for_tensors());
  CHECK(segmap::tune_allocator_for_tensors());  // idempotent
  const std::size_t mmapped_before = mallinfo2().hblkhd;
  for (int i = 0; i < 3; ++i) {
    void* p = std::malloc(std::size_t(200) << 20);  // an activation of 200 MiB
    REQUIRE(p != nullptr);
    CHECK(mallinfo2().hblkhd == mmapped_before);
    std::free(p);
  }
#else
  WARN("not glibc: the allocator is not tuned");
#endif
}
