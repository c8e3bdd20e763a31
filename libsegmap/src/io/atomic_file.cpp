#include "segmap/io/atomic_file.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <mutex>
#include <set>
#include <system_error>

#include <signal.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include "segmap/common/error.hpp"

namespace segmap::io {

namespace fs = std::filesystem;

namespace {
// A temporary of our writers: "<name>.tmp-<digits>"; the pid, or 0 when `name` is not one.
long temporary_owner(const std::string& name) {
  const auto at = name.rfind(".tmp-");
  if (at == std::string::npos || at == 0 || at + 5 >= name.size()) return 0;
  long pid = 0;
  for (std::size_t i = at + 5; i < name.size(); ++i) {
    if (name[i] < '0' || name[i] > '9' || pid > 100000000) return 0;
    pid = pid * 10 + (name[i] - '0');
  }
  return pid;
}

void remove_stale_temporaries_once(const fs::path& dir) {
  static std::mutex mutex;
  static std::set<fs::path> done;
  {
    std::lock_guard<std::mutex> lock(mutex);
    if (!done.insert(dir).second) return;
  }
  std::error_code ec;
  for (fs::directory_iterator it(dir.empty() ? fs::path(".") : dir, ec), end; !ec && it != end; it.increment(ec)) {
    const long pid = temporary_owner(it->path().filename().string());
    if (pid <= 0 || pid == ::getpid()) continue;
    if (::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH) continue;  // its writer may still run
    std::error_code rm;
    fs::remove_all(it->path(), rm);
  }
}
}  // namespace

fs::path temporary_path_for(const fs::path& path) {
  remove_stale_temporaries_once(path.parent_path());
  return path.string() + ".tmp-" + std::to_string(::getpid());
}

void rename_into_place(const fs::path& tmp, const fs::path& path, const std::string& what) {
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (!ec) return;
  std::string reason = ec.message();  // before any other call can reset it
  if (fs::is_directory(path) && !fs::is_directory(tmp)) reason = "it is an existing folder";
  std::error_code rm;
  fs::remove_all(tmp, rm);
  throw OutputError(path.string() + ": cannot rename the " + what + " into place: " + reason);
}

std::string write_failure_hint(const fs::path& path) {
  const fs::path dir = path.has_parent_path() ? path.parent_path() : fs::path(".");
  if (::access(dir.c_str(), W_OK) != 0) return "no permission to write in " + dir.string() + " (" + std::strerror(errno) + ")";
  struct statvfs st {};
  if (::statvfs(dir.c_str(), &st) == 0) {
    const unsigned long long free_bytes = static_cast<unsigned long long>(st.f_bavail) * st.f_frsize;
    if (free_bytes < (64ull << 20))
      return "no space left on the disk of " + dir.string() + " (" + std::to_string(free_bytes) + " bytes free)";
  }
  return {};
}

void require_writable_dir(const fs::path& dir) {
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    throw OutputError(dir.string() + ": the output folder is " + file_kind(dir) + ", not a folder");
  fs::create_directories(dir, ec);
  if (ec) throw OutputError(dir.string() + ": cannot create the output folder: " + ec.message());
  if (!fs::is_directory(dir)) throw OutputError(dir.string() + ": the output path is not a folder");
  if (::access(dir.c_str(), W_OK | X_OK) != 0)
    throw OutputError(dir.string() + ": no permission to write in the output folder (" + std::strerror(errno) + ")");
}

void write_file_atomic(const fs::path& path, const void* data, std::size_t size) {
  std::error_code ec;
  if (path.has_parent_path()) {
    fs::create_directories(path.parent_path(), ec);
    if (ec) throw OutputError(path.parent_path().string() + ": cannot create folder: " + ec.message());
  }
  const fs::path tmp = temporary_path_for(path);
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw OutputError(path.string() + ": cannot write: " + std::strerror(errno));
  const bool wrote = size == 0 || std::fwrite(data, 1, size, f) == size;
  int err = wrote ? 0 : errno;
  if (std::fflush(f) != 0 && err == 0) err = errno;
  if (std::fclose(f) != 0 && err == 0) err = errno;
  if (!wrote && err == 0) err = EIO;
  if (err != 0) {
    fs::remove(tmp, ec);
    throw OutputError(path.string() + ": write failed: " + std::strerror(err));
  }
  rename_into_place(tmp, path);
}

std::string file_kind(const fs::path& path) {
  std::error_code ec;
  const auto st = fs::symlink_status(path, ec);
  if (ec || st.type() == fs::file_type::not_found) return "missing";
  if (st.type() == fs::file_type::symlink && !fs::exists(path, ec)) return "a broken link";
  switch (fs::status(path, ec).type()) {
    case fs::file_type::regular: return "a regular file";
    case fs::file_type::directory: return "a folder";
    case fs::file_type::block:
    case fs::file_type::character: return "a device";
    case fs::file_type::fifo: return "a pipe";
    case fs::file_type::socket: return "a socket";
    default: return "not a file";
  }
}

void require_regular_file(const fs::path& path) {
  std::error_code ec;
  if (fs::is_regular_file(path, ec)) return;
  const std::string kind = file_kind(path);
  if (kind == "missing") throw InputError(path.string() + ": no such file");
  throw InputError(path.string() + ": is not a regular file (" + kind + ")");
}

std::string output_path_problem(const fs::path& path, OutputKind kind) {
  std::error_code ec;
  if (path.empty()) return "an empty output path";
  if (kind == OutputKind::File && fs::is_directory(path, ec))
    return path.string() + ": the output path is an existing folder, not a file";
  if (kind == OutputKind::Folder && fs::exists(path, ec) && !fs::is_directory(path, ec))
    return path.string() + ": the output folder is " + file_kind(path) + ", not a folder";
  // The nearest folder that exists must be writable; the missing ones below it are made when written.
  fs::path dir = fs::exists(path, ec) && fs::is_directory(path, ec) ? path
                 : path.has_parent_path()                          ? path.parent_path()
                                                                   : fs::path(".");
  while (!fs::exists(dir, ec) && dir.has_parent_path() && dir.parent_path() != dir) dir = dir.parent_path();
  if (!fs::is_directory(dir, ec))
    return path.string() + ": cannot make the output there: " + dir.string() + " is " + file_kind(dir) +
           ", not a folder";
  if (::access(dir.c_str(), W_OK | X_OK) != 0)
    return path.string() + ": no permission to write the output in " + dir.string() + " (" + std::strerror(errno) +
           ")";
  return {};
}

void require_writable_file(const fs::path& path) {
  const std::string problem = output_path_problem(path, OutputKind::File);
  if (!problem.empty()) throw OutputError(problem);
}

std::string read_file(const fs::path& path) {
  require_regular_file(path);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": cannot open: " + std::strerror(errno));
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw InputError(path.string() + ": read error");
  return ss.str();
}

}  // namespace segmap::io
