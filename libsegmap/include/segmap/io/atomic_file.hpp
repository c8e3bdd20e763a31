#pragma once
// Write-then-rename: a reader never sees a half-written output, and a killed or
// failing writer (disk full) leaves the previous file, or nothing, in place.

#include <cstddef>
#include <filesystem>
#include <string>
#include <string_view>

#include "segmap/common/input_policy.hpp"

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

/// What every input file must satisfy, whatever its kind (policy::Invariant).
inline constexpr policy::Invariant kInputFileInvariants[] = {
    {"file.exists", "an input file named on the command line, in a config or by a folder's layout exists",
     policy::Treatment::Error, "no such file", "io::require_regular_file, every reader"},
    {"file.regular", "it is a regular file (or a link to one), not a folder, device or socket",
     policy::Treatment::Error, "is not a regular file", "io::require_regular_file, every reader"},
    {"file.readable", "it can be opened and read", policy::Treatment::Error, "cannot open",
     "io::require_regular_file, every reader"},
};
/// What every output path must satisfy, checked before the first input is read.
inline constexpr policy::Invariant kOutputInvariants[] = {
    {"output.writable",
     "the output folder, or the folder of an output file, exists or can be made, and files can be made in it",
     policy::Treatment::Error, "output", "io::require_writable_dir, io::require_writable_file"},
    {"output.not_folder", "an output file's path is not an existing folder", policy::Treatment::Error,
     "is an existing folder", "io::require_writable_file, io::rename_into_place"},
};

/// "a folder", "a socket", "a broken link", "missing", ... (for messages about an entry that is not a
/// regular file).
std::string file_kind(const std::filesystem::path& path);
/// Throws InputError "<path>: no such file" or "<path>: is not a regular file (a folder)".
void require_regular_file(const std::filesystem::path& path);
/// The same check for an output file, before any work: `path` is not a folder, and its folder exists
/// or can be made and is writable (it is not created). Throws OutputError naming the path.
void require_writable_file(const std::filesystem::path& path);

/// What an output path can be.
enum class OutputKind { File, Folder, Either };
/// Why nothing could be written at `path`, or "" when it can: the path is not of the other kind, and
/// the nearest folder of it that exists is a writable folder (nothing is created).
std::string output_path_problem(const std::filesystem::path& path, OutputKind kind);

/// Reads a whole file; throws InputError naming the file when it cannot.
std::string read_file(const std::filesystem::path& path);

}  // namespace segmap::io
