#pragma once
// Fixed-size values into and out of the byte strings of our binary files (map files, segment maps,
// Scan Context databases, binary PLY): the host's little-endian byte order (x86-64, aarch64).

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>

namespace segmap::io {

inline constexpr std::uint64_t kFnv1a64Basis = 0xcbf29ce484222325ull;

/// FNV-1a 64 of a byte string, continuing from `h`: the checksums of map files, approximate indexes and
/// Scan Context databases, model fingerprints, and the trainer's checks that its ranks hold the same bytes.
inline std::uint64_t fnv1a64(const void* data, std::size_t size, std::uint64_t h = kFnv1a64Basis) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < size; ++i) h = (h ^ p[i]) * 0x100000001b3ull;
  return h;
}

/// Appends the bytes of `value`.
template <class T>
void append_bytes(std::string& out, const T& value) {
  out.append(reinterpret_cast<const char*>(&value), sizeof(T));
}

/// The value whose bytes start at `offset` of `bytes` (the caller checks that they are there).
template <class T>
T bytes_at(const std::string& bytes, std::size_t offset) {
  T value;
  std::memcpy(&value, bytes.data() + offset, sizeof(T));
  return value;
}

}  // namespace segmap::io
