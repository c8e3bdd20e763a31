#include "segmap/io/npy.hpp"

#include "segmap/io/atomic_file.hpp"

namespace segmap::io {

std::string npy_float32(const float* row_major, std::size_t rows, std::size_t cols) {
  // Magic, version 1.0, little-endian u16 header length, a Python dict literal padded with spaces to a
  // multiple of 64 bytes (magic and length included) and ended by a newline, then the data.
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': (" + std::to_string(rows) + ", " +
                       std::to_string(cols) + "), }";
  while ((10 + header.size() + 1) % 64 != 0) header += ' ';
  header += '\n';
  std::string bytes("\x93NUMPY\x01\x00", 8);
  bytes += static_cast<char>(header.size() & 0xff);
  bytes += static_cast<char>(header.size() >> 8);
  bytes += header;
  bytes.append(reinterpret_cast<const char*>(row_major), sizeof(float) * rows * cols);
  return bytes;
}

void write_npy_float32(const std::filesystem::path& path, const float* row_major, std::size_t rows,
                       std::size_t cols) {
  write_file_atomic(path, npy_float32(row_major, rows, cols));
}

}  // namespace segmap::io
