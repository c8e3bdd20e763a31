#pragma once
// The byte strings of our binary files (map files, Scan Context databases, binary PLY): fixed-size
// values in the host's little-endian byte order (x86-64, aarch64), written by append_bytes /
// append_string and read back by one ByteReader, whose truncation errors name the file and what was
// being read; fnv1a64, their checksum.

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <utility>

#include "segmap/common/error.hpp"

namespace segmap::io {

inline constexpr std::uint64_t kFnv1a64Basis = 0xcbf29ce484222325ull;
inline constexpr std::uint64_t kFnv1a64Prime = 0x100000001b3ull;

/// FNV-1a 64 of a byte string, continuing from `h`: the checksums of map files and Scan Context
/// databases, model fingerprints, and the trainer's checks that its ranks hold the same bytes.
inline std::uint64_t fnv1a64(const void* data, std::size_t size, std::uint64_t h = kFnv1a64Basis) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < size; ++i) h = (h ^ p[i]) * kFnv1a64Prime;
  return h;
}

/// Appends the bytes of `value`.
template <class T>
void append_bytes(std::string& out, const T& value) {
  out.append(reinterpret_cast<const char*>(&value), sizeof(T));
}

/// Appends a u32 byte count and the bytes of `value` (ByteReader::get_string reads it back).
inline void append_string(std::string& out, const std::string& value) {
  append_bytes(out, static_cast<std::uint32_t>(value.size()));
  out += value;
}

/// Reads a byte string front to back. Running out of bytes is an InputError
/// "<file>: truncated <kind>: <size> bytes, ends inside <what>", `what` naming the field being read.
class ByteReader {
 public:
  /// `bytes` must outlive the reader; `file` names it in errors, `kind` says what it holds ("map file").
  ByteReader(const std::string& bytes, std::string file, std::string kind)
      : s_(bytes), file_(std::move(file)), kind_(std::move(kind)) {}

  /// InputError unless `n` more bytes are there.
  void need(std::size_t n, const std::string& what) const {
    if (s_.size() - off_ < n)
      throw InputError(file_ + ": truncated " + kind_ + ": " + std::to_string(s_.size()) + " bytes, ends inside " + what);
  }
  template <class T>
  T get(const std::string& what) {
    need(sizeof(T), what);
    T v;
    std::memcpy(&v, s_.data() + off_, sizeof(T));
    off_ += sizeof(T);
    return v;
  }
  /// A string of append_string; a byte count above `max_bytes` is "corrupt".
  std::string get_string(const std::string& what, std::size_t max_bytes = std::size_t{1} << 20) {
    const auto n = get<std::uint32_t>(what);
    if (n > max_bytes) throw corrupt(what + " of " + std::to_string(n) + " bytes");
    need(n, what);
    std::string v = s_.substr(off_, n);
    off_ += n;
    return v;
  }
  /// Copies the next `n` bytes to `dst` (which may be null when `n` is 0).
  void copy(void* dst, std::size_t n, const std::string& what) {
    need(n, what);
    if (n > 0) std::memcpy(dst, s_.data() + off_, n);
    off_ += n;
  }
  void skip(std::size_t n, const std::string& what) {
    need(n, what);
    off_ += n;
  }
  /// The InputError "<file>: corrupt <kind>: <problem>", for the caller to throw.
  InputError corrupt(const std::string& problem) const {
    return InputError(file_ + ": corrupt " + kind_ + ": " + problem);
  }
  std::size_t offset() const { return off_; }
  /// Moves to `offset` (at most the size).
  void seek(std::size_t offset) { off_ = offset < s_.size() ? offset : s_.size(); }
  std::size_t left() const { return s_.size() - off_; }
  std::size_t size() const { return s_.size(); }

 private:
  const std::string& s_;
  std::string file_;
  std::string kind_;
  std::size_t off_ = 0;
};

}  // namespace segmap::io
