#pragma once
// Fixed-size values into and out of the byte strings of our binary files (map files, segment maps,
// Scan Context databases, binary PLY): the host's little-endian byte order (x86-64, aarch64).

#include <cstddef>
#include <cstring>
#include <string>

namespace segmap::io {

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
