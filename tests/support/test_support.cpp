#include "test_support.hpp"

#include <array>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>

#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>

namespace segmap::test {

TempDir::TempDir(const std::string& tag) {
  static std::atomic<int> counter{0};
  path_ = fs::temp_directory_path() /
          (tag + "-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
  fs::remove_all(path_);
  fs::create_directories(path_);
}

TempDir::~TempDir() {
  std::error_code ec;
  fs::remove_all(path_, ec);
}

std::optional<fs::path> kitti_fixtures(const char* test_name) {
  const char* env = std::getenv("SEGMAP_KITTI_FIXTURES");
  if (!env || !*env) {
    WARN("SKIPPED " << test_name << ": SEGMAP_KITTI_FIXTURES is not set (point it at ../shared/kitti)");
    return std::nullopt;
  }
  if (!fs::is_directory(env)) FAIL("SEGMAP_KITTI_FIXTURES=" << env << " is not a folder");
  return fs::path(env);
}

std::optional<fs::path> kitti_odometry_fixture(const char* test_name) {
  const char* env = std::getenv("SEGMAP_KITTI_ODOMETRY");
  if (!env || !*env) {
    WARN("SKIPPED " << test_name << ": SEGMAP_KITTI_ODOMETRY is not set (point it at ../shared/kitti-odometry)");
    return std::nullopt;
  }
  if (!fs::is_directory(env)) FAIL("SEGMAP_KITTI_ODOMETRY=" << env << " is not a folder");
  return fs::path(env);
}

CommandResult run_command(const std::string& command) {
  CommandResult r;
  FILE* p = ::popen((command + " 2>&1").c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf{};
  std::size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) r.output.append(buf.data(), n);
  const int status = ::pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

std::string app_path(const std::string& name) { return std::string(SEGMAP_TEST_BIN_DIR) + "/" + name; }

void write_text(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream(path) << text;
}

}  // namespace segmap::test
