#pragma once
// NumPy's .npy format (version 1.0) for float32 matrices, written atomically: numpy.load reads it.

#include <cstddef>
#include <filesystem>
#include <string>

namespace segmap::io {

/// The bytes of a .npy file holding a C-order (row-major) float32 matrix of `rows` x `cols`.
std::string npy_float32(const float* row_major, std::size_t rows, std::size_t cols);

/// Writes npy_float32(...) to `path` with write_file_atomic.
void write_npy_float32(const std::filesystem::path& path, const float* row_major, std::size_t rows, std::size_t cols);

}  // namespace segmap::io
