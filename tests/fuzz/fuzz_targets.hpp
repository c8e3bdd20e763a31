#pragma once
// Fuzz targets of the input readers (docs/architecture.md, "Bad input"). Each target writes
// the fuzzer's bytes to a scratch file and runs one reader on it. The contract it checks: the reader
// either returns a value that satisfies the reader's own invariants, or throws a segmap::Error whose
// message names the file. Anything else (another exception, a crash, a sanitizer report, a broken
// invariant) aborts with a message naming the target and the input.
//
// Built twice: with clang and libFuzzer for fuzzing (tests/fuzz/libfuzzer/, scripts/fuzz.sh), and with
// the main build as segmap-fuzz-replay, which writes the seed corpus and replays it and the crash
// regressions under tests/fuzz/regressions/ in every test run.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace segmap::fuzz {

struct Target {
  const char* name;
  const char* reads;  ///< the reader and the file it stands for
  void (*run)(const std::uint8_t* data, std::size_t size);
};

/// Every target, in a fixed order.
const std::vector<Target>& targets();
/// nullptr when there is none of that name.
const Target* find_target(const std::string& name);

/// Writes the seed corpus, made by segmap's own writers: dir/<target>/<seed> for every target.
/// Returns the number of files written.
std::size_t write_seeds(const std::filesystem::path& dir);

/// What the next failure report calls the input (a file name); "" for the fuzzer's own inputs.
void set_input_name(const std::string& name);

}  // namespace segmap::fuzz
