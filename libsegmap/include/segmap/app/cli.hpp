#pragma once
// What every segmap-* executable shares: the common options, the config loading
// order, and the rule "one clear line on stderr and a non-zero exit on error".

#include <functional>
#include <iostream>
#include <list>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "segmap/app/yaml_config.hpp"
#include "segmap/io/atomic_file.hpp"

namespace segmap::app {

struct CommonOptions {
  std::string config_file;
  std::vector<std::string> overrides;
  bool verbose = false;
  bool print_config = false;
  /// Flags that stand for one config key (add_shorthand), applied after every --set.
  struct Shorthand {
    std::string flag, key, value;
    CLI::Option* option = nullptr;
  };
  std::list<Shorthand> shorthands;  // a list: CLI11 keeps pointers to the values
};

/// Adds --config, --set, --verbose and --print-config.
void add_common_options(CLI::App& app, CommonOptions& opts);

/// `flag VALUE` as a shorthand for `--set key=VALUE`: the value is read and range-checked by the config
/// system like any other (a negative --epochs is an error, never a silent default), and messages name
/// the flag.
CLI::Option* add_shorthand(CLI::App& app, CommonOptions& opts, const std::string& flag, const std::string& key,
                           const std::string& help);

/// CLI11 check of an output option (`->check(app::output_check(io::OutputKind::File))`): when the command
/// line is parsed, before any input is read, the path must be writable (io::output_path_problem).
CLI::Validator output_check(io::OutputKind kind);

/// The --set overrides, then the shorthand flags given, as labelled overrides.
std::vector<Override> overrides_of(const CommonOptions& opts);

/// Parses the command line and runs `body`. Bad usage (an unknown option or subcommand, a missing
/// value) is one line "<app>: error: <message> (run with --help for usage)" on stderr and exit code 2;
/// --help exits 0; any exception of `body` becomes one line "<app>: error: <message>" and exit code 1.
int run(CLI::App& app, int argc, char** argv, const std::function<int()>& body);

/// Loads the config of type S from the common options; with --print-config
/// prints it as YAML to stdout and returns true (the app should then exit 0).
template <class S>
bool load_or_print(const CommonOptions& opts, S& cfg) {
  cfg = load_labelled_config<S>(opts.config_file, overrides_of(opts));
  if (opts.print_config) {
    std::cout << to_yaml(cfg);
    return true;
  }
  return false;
}

/// Message on stderr prefixed with the program name: "<app>: warning: ...".
void warn(const std::string& message);
/// Printed only with --verbose.
void verbose(const std::string& message);
void set_verbose(bool on);

/// Runs a plotting script with $SEGMAP_PYTHON, else Debian's /usr/bin/python3 (where python3-matplotlib
/// lives; a python3 earlier on PATH may lack it), every argument quoted. On failure warns, naming the
/// command, and returns false: the CSVs behind the plots are complete either way.
bool run_python_script(const std::string& script, const std::vector<std::string>& args);

}  // namespace segmap::app
