#pragma once
// Write-then-rename: a reader never sees a half-written output, and a killed or
// failing writer (disk full) leaves the previous file, or nothing, in place.

#include <cstddef>
#include <filesystem>
#include <string>
#include <string_view>

namespace segmap::io {

/// Writes `size` bytes to `path` atomically (temporary file in the same folder,
/// fsync-free flush and check, then rename). Creates missing parent folders.
/// Throws OutputError naming the file and the system's reason.
void write_file_atomic(const std::filesystem::path& path, const void* data, std::size_t size);
inline void write_file_atomic(const std::filesystem::path& path, std::string_view text) {
  write_file_atomic(path, text.data(), text.size());
}

/// The temporary name used for `path` while it is being written: `<name>.tmp-<pid>`. The first call
/// for a folder in a process removes that folder's stale temporaries: `*.tmp-<pid>` entries whose
/// writer (process <pid>) no longer runs, left by a writer that was killed.
std::filesystem::path temporary_path_for(const std::filesystem::path& path);

/// Renames the finished temporary `tmp` (a file or a folder) to `path`, replacing it. On failure
/// removes `tmp` and throws OutputError naming `path` and the real reason (`what`: what is renamed).
void rename_into_place(const std::filesystem::path& tmp, const std::filesystem::path& path,
                       const std::string& what = "temporary file");

/// Why a write into `path`'s folder may have failed when the writer (HDF5, LibTorch) does not say:
/// "no permission to write in DIR", "no space left on the disk of DIR (N bytes free)", or "".
std::string write_failure_hint(const std::filesystem::path& path);

/// Creates `dir` (and its parents) when missing and checks that files can be made in it, before any
/// work whose results would go there. Throws OutputError naming the folder and the reason.
void require_writable_dir(const std::filesystem::path& dir);

/// Reads a whole file; throws InputError naming the file when it cannot.
std::string read_file(const std::filesystem::path& path);

}  // namespace segmap::io
