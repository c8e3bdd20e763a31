#pragma once
// The C allocator and large tensors.
//
// glibc serves every allocation above its mmap threshold (at most 32 MiB) with a fresh mmap
// and returns it to the kernel on free. A CNN forward or backward pass allocates and frees
// activations of tens to hundreds of MiB per call, so each call page-faults every one of
// their pages in again, which makes training steps and the descriptor several times slower
// (docs/benchmarks.md, "Trainer").
//
// tune_allocator_for_tensors() makes glibc keep such memory in the heap instead: no mmap for
// large blocks (M_MMAP_MAX 0), memory released to the kernel only when more than 1 GiB is free
// at the top of the heap (M_TRIM_THRESHOLD), and the heap grown 256 MiB at a time (M_TOP_PAD).
// The cost is that a process keeps up to about 1 GiB of freed memory mapped.
// The CnnDescriber and the trainer call it (CnnDescriberConfig::tune_allocator turns it off);
// it does nothing on a C library other than glibc. Idempotent and thread-safe.

namespace segmap {

/// Returns true when the allocator was tuned (glibc), false otherwise.
bool tune_allocator_for_tensors();

}  // namespace segmap
