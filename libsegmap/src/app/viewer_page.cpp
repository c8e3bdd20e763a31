#include "segmap/app/viewer_page.hpp"

#include <system_error>

namespace segmap::app {

namespace fs = std::filesystem;

fs::path viewer_template_path() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec) return {};
  const fs::path p = exe.parent_path().parent_path() / "share" / "segmap" / "viewer" / "index.html";
  return fs::is_regular_file(p, ec) ? p : fs::path();
}

}  // namespace segmap::app
