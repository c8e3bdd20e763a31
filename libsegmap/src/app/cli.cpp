#include "segmap/app/cli.hpp"

#include <algorithm>
#include <cstdlib>
#include <filesystem>

namespace segmap::app {

namespace {
std::string g_app_name = "segmap";
bool g_verbose = false;

std::string one_line(std::string s) {
  std::replace(s.begin(), s.end(), '\n', ' ');
  return s;
}
}  // namespace

void add_common_options(CLI::App& app, CommonOptions& opts) {
  app.add_option("--config", opts.config_file, "YAML config file (see configs/); defaults otherwise")
      ->check(CLI::ExistingFile);
  app.add_option("--set", opts.overrides,
                 "Override a config value, KEY=VALUE with a dotted key (repeatable), "
                 "applied after --config");
  app.add_flag("--verbose,-v", opts.verbose, "Print more about what is done");
  app.add_flag("--print-config", opts.print_config,
               "Print the effective configuration as YAML (usable as --config) and exit");
}

CLI::Option* add_shorthand(CLI::App& app, CommonOptions& opts, const std::string& flag, const std::string& key,
                           const std::string& help) {
  opts.shorthands.push_back({flag, key, {}, nullptr});
  auto& sh = opts.shorthands.back();
  sh.option = app.add_option(flag, sh.value, help);
  return sh.option;
}

CLI::Validator output_check(io::OutputKind kind) {
  return CLI::Validator([kind](std::string& path) { return io::output_path_problem(path, kind); },
                        kind == io::OutputKind::Folder ? "OUTPUT FOLDER" : "OUTPUT");
}

std::vector<Override> overrides_of(const CommonOptions& opts) {
  std::vector<Override> out;
  for (const std::string& o : opts.overrides) out.push_back({o, "--set " + o});
  for (const auto& sh : opts.shorthands)
    if (sh.option && sh.option->count() > 0) out.push_back({sh.key + "=" + sh.value, sh.flag + " " + sh.value});
  return out;
}

int run(CLI::App& app, int argc, char** argv, const std::function<int()>& body) {
  g_app_name = app.get_name();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --help-all
    // One line on stderr, as for every other error; exit 2 for bad usage.
    std::string msg = e.what();
    const auto subs = app.get_subcommands([](const CLI::App*) { return true; });
    if (!subs.empty() && app.get_require_subcommand_min() > 0 && app.get_subcommands().empty()) {
      std::vector<std::string> names;
      std::string list;
      for (const CLI::App* sub : subs) {
        names.push_back(sub->get_name());
        list += " " + sub->get_name();
      }
      const std::string first = argc > 1 ? argv[1] : "";
      if (first.empty() || first[0] == '-') {
        msg = "a subcommand is required, one of:" + list;
      } else if (std::find(names.begin(), names.end(), first) == names.end()) {
        msg = "unknown subcommand '" + printable(first) + "'";
        const std::string near = closest_key(first, names);
        if (!near.empty()) msg += " (did you mean '" + near + "'?)";
        msg += "; the subcommands:" + list;
      }
    }
    std::cerr << app.get_name() << ": error: " << one_line(msg) << " (run with --help for usage)" << std::endl;
    return 2;
  }
  try {
    return body();
  } catch (const std::exception& e) {
    std::cerr << g_app_name << ": error: " << one_line(e.what()) << std::endl;
    return 1;
  }
}

void warn(const std::string& message) {
  std::cerr << g_app_name << ": warning: " << one_line(message) << std::endl;
}

void verbose(const std::string& message) {
  if (g_verbose) std::cerr << g_app_name << ": " << message << std::endl;
}

void set_verbose(bool on) { g_verbose = on; }

bool run_python_script(const std::string& script, const std::vector<std::string>& args) {
  const auto quote = [](const std::string& a) {
    std::string q = "'";
    for (char c : a) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return q + "'";
  };
  if (!std::filesystem::exists(script)) {
    warn("plot script " + script + " not found; the CSV files are written, plots skipped");
    return false;
  }
  const char* py = std::getenv("SEGMAP_PYTHON");
  std::string cmd = quote(py && *py ? py : (std::filesystem::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3"));
  cmd += " " + quote(script);
  for (const std::string& a : args) cmd += " " + quote(a);
  const int rc = std::system(cmd.c_str());
  if (rc != 0) {
    warn("plots not made (" + cmd + " exited with " + std::to_string(rc) +
         "); is python3-matplotlib installed (apt-get install python3-matplotlib)? The CSV files are kept");
    return false;
  }
  return true;
}

}  // namespace segmap::app
