#pragma once
// Helpers shared by the tests: temporary folders, the real-KITTI fixture folder,
// running our executables.

#include <filesystem>
#include <optional>
#include <string>

namespace segmap::test {

namespace fs = std::filesystem;

/// A fresh folder under the system temp dir, removed when it goes out of scope.
class TempDir {
 public:
  explicit TempDir(const std::string& tag = "segmap-test");
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const fs::path& path() const { return path_; }
  fs::path operator/(const std::string& p) const { return path_ / p; }

 private:
  fs::path path_;
};

/// $SEGMAP_KITTI_FIXTURES, or nullopt (with a WARN naming the test that skips).
std::optional<fs::path> kitti_fixtures(const char* test_name);
/// $SEGMAP_KITTI_ODOMETRY (eleven consecutive real KITTI 00 scans with ground truth), or nullopt with a WARN.
std::optional<fs::path> kitti_odometry_fixture(const char* test_name);

struct CommandResult {
  int exit_code = -1;
  std::string output;  // stdout and stderr together
};
/// Runs a shell command, capturing its output.
CommandResult run_command(const std::string& command);
/// Path of one of our executables in the build tree (build/bin/NAME).
std::string app_path(const std::string& name);

void write_text(const fs::path& path, const std::string& text);

}  // namespace segmap::test
