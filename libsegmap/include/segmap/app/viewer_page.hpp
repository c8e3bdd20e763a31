#pragma once
// Where a program finds the viewer's page template (docs/viewer.md).

#include <filesystem>

namespace segmap::app {

/// The page template (index.html) that the build made from libsegmap/viewer/, next to this executable
/// (<bin>/../share/segmap/viewer/index.html, in the build tree and installed), or empty when it is missing
/// (the build found no libjs-three).
std::filesystem::path viewer_template_path();

}  // namespace segmap::app
