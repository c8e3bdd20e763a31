// segmap-fuzz-replay: writes the seed corpus of the fuzz targets and runs saved inputs through them
// without libFuzzer (every test run replays the seeds and tests/fuzz/regressions/ this way).
//
//   segmap-fuzz-replay list                  the targets and what they read
//   segmap-fuzz-replay seeds DIR             write the seed corpus: DIR/<target>/...
//   segmap-fuzz-replay run TARGET PATH...    run files (folders: every file below) through TARGET
//   segmap-fuzz-replay all ROOT...           run ROOT/<target>/ through each target, for every ROOT
//
// Exit 0 when every input ran clean; a finding aborts with a line naming the target and the input.

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iterator>

#include "fuzz_targets.hpp"

namespace fs = std::filesystem;
using segmap::fuzz::Target;

namespace {

std::vector<fs::path> files_under(const fs::path& p) {
  std::vector<fs::path> out;
  if (fs::is_regular_file(p)) {
    out.push_back(p);
  } else if (fs::is_directory(p)) {
    for (const auto& e : fs::recursive_directory_iterator(p))
      if (e.is_regular_file() && e.path().filename().string()[0] != '.') out.push_back(e.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::size_t run_files(const Target& t, const std::vector<fs::path>& files) {
  for (const fs::path& f : files) {
    std::ifstream in(f, std::ios::binary);
    if (!in) {
      std::fprintf(stderr, "segmap-fuzz-replay: cannot read %s\n", f.c_str());
      std::exit(1);
    }
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    segmap::fuzz::set_input_name(f.string());
    t.run(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
  }
  return files.size();
}

int usage() {
  std::fprintf(stderr,
               "usage: segmap-fuzz-replay list | seeds DIR | run TARGET PATH... | all ROOT...\n"
               "targets:");
  for (const Target& t : segmap::fuzz::targets()) std::fprintf(stderr, " %s", t.name);
  std::fprintf(stderr, "\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) return usage();
  const std::string cmd = argv[1];
  try {
    if (cmd == "list" && argc == 2) {
      for (const Target& t : segmap::fuzz::targets()) std::printf("%-8s %s\n", t.name, t.reads);
      return 0;
    }
    if (cmd == "seeds" && argc == 3) {
      const std::size_t n = segmap::fuzz::write_seeds(argv[2]);
      std::printf("segmap-fuzz-replay: wrote %zu seed files under %s\n", n, argv[2]);
      return 0;
    }
    if (cmd == "run" && argc >= 4) {
      const Target* t = segmap::fuzz::find_target(argv[2]);
      if (!t) {
        std::fprintf(stderr, "segmap-fuzz-replay: no target '%s'\n", argv[2]);
        return usage();
      }
      std::size_t n = 0;
      for (int i = 3; i < argc; ++i) n += run_files(*t, files_under(argv[i]));
      std::printf("segmap-fuzz-replay: %zu inputs ran clean through '%s'\n", n, t->name);
      return 0;
    }
    if (cmd == "all" && argc >= 3) {
      for (int i = 2; i < argc; ++i) {
        if (!fs::is_directory(argv[i])) {
          std::fprintf(stderr, "segmap-fuzz-replay: %s: not a folder\n", argv[i]);
          return 1;
        }
        for (const Target& t : segmap::fuzz::targets()) {
          const std::size_t n = run_files(t, files_under(fs::path(argv[i]) / t.name));
          std::printf("segmap-fuzz-replay: %s/%s: %zu inputs ran clean\n", argv[i], t.name, n);
        }
      }
      return 0;
    }
  } catch (const std::exception& e) {  // seeds: a writer failed (disk full, ...)
    std::fprintf(stderr, "segmap-fuzz-replay: error: %s\n", e.what());
    return 1;
  }
  return usage();
}
