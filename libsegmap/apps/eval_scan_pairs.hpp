#pragma once
// segmap-eval scan-pairs: descriptor retrieval between the segments of pairs of real scans
// (evaluation/scan_pairs.hpp), for every descriptor given, as CSV, a table and a plot.

#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "segmap/app/cli.hpp"

namespace segmap::app {

struct ScanPairOptions {
  CommonOptions common;
  std::vector<std::string> kitti;   ///< dataset folders
  std::vector<std::string> pairs;   ///< a pair list for each folder (or none: pairs within a distance)
  std::string sequence = "00";      ///< without --pairs: the sequence whose scan pairs are taken
  std::vector<std::string> models;  ///< NAME=FILE
  std::vector<std::string> baselines;
  std::string out = "eval-scan-pairs";
};

/// Adds the subcommand's options.
void add_scan_pair_options(CLI::App& sub, ScanPairOptions& opts);
/// Runs it; returns the exit code.
int run_scan_pairs(const ScanPairOptions& opts);

}  // namespace segmap::app
