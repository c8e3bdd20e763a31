#pragma once
// The integer kernel of DescriptorIndex's int8 storage (descriptor_index.hpp), declared here for
// its test: the same int32 sums with AVX-512 VNNI (vpdpwssd on 256-bit registers) or AVX2
// (vpmaddwd + vpaddd), whichever the CPU has, and in plain C++.
//
// Codes in blocks of kLanes entries: block b holds, for each dimension pair p, the 16 codes
// (entry 0 dim 2p, entry 0 dim 2p+1, entry 1 dim 2p, ...) at b * kLanes * 2 * pairs + 16 p.
// `wpair` holds per query `pairs` int32, each two int16 weights (dimension 2p in the low half).
// out[j * rows + i] = sum_d w_j[d] code_i[d] for every entry i of the blocks, rows = kLanes blocks.

#include <cstddef>
#include <cstdint>

namespace segmap::recognition::int8 {

constexpr int kLanes = 8;

/// Instruction sets, slowest first.
enum class Kernel { kPlain = 0, kAvx2 = 1, kAvx512Vnni = 2 };
/// The fastest kernel this CPU runs.
Kernel best_kernel();
const char* kernel_name(Kernel k);

/// With `kernel` or, when the CPU lacks it, the best it has.
void pair_dots(const std::int8_t* codes, int pairs, std::size_t blocks, const std::int32_t* wpair, int nq,
               std::int32_t* out, Kernel kernel = Kernel::kAvx512Vnni);

}  // namespace segmap::recognition::int8
