// Config structs <-> YAML: defaults in one place, unknown keys and bad values are errors.

#include <catch2/catch.hpp>

#include "segmap/app/yaml_config.hpp"
#include "test_support.hpp"

using namespace segmap;
using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;
using test::TempDir;
using test::write_text;

namespace {
struct Inner {
  double radius_m = 50.0;
  int min_points = 1;
  template <class V>
  void visit(V& v) {
    v.field("radius_m", radius_m, "Radius [m].", {1.0, 500.0});
    v.field("min_points", min_points, "Points per voxel.", {1, 1000});
  }
};
struct Sample {
  double voxel_size_m = 0.1;
  std::uint64_t seed = 42;
  bool enabled = true;
  std::string method = "euclidean";
  std::string name = "a \"quoted\" name";
  float gain = 1.5f;
  Inner local_map;
  template <class V>
  void visit(V& v) {
    v.field("voxel_size_m", voxel_size_m, "Voxel side [m].", {0.01, 10.0});
    v.field("seed", seed, "Random seed.");
    v.field("enabled", enabled, "Switch.");
    v.choice("method", method, {"euclidean", "smoothness"}, "Segmenter.");
    v.field("name", name, "Free text.");
    v.field("gain", gain, "A float.", {0.0, 10.0});
    v.section("local_map", local_map, "The local map.");
  }
  bool operator==(const Sample& o) const {
    return voxel_size_m == o.voxel_size_m && seed == o.seed && enabled == o.enabled && method == o.method &&
           name == o.name && gain == o.gain && local_map.radius_m == o.local_map.radius_m &&
           local_map.min_points == o.local_map.min_points;
  }
};
}  // namespace

TEST_CASE("defaults come from the struct, a file overrides only what it names", "[config]") {
  TempDir d;
  write_text(d / "c.yaml", "voxel_size_m: 0.25\nlocal_map:\n  radius_m: 30\n");
  const auto c = app::load_config<Sample>((d / "c.yaml").string());
  CHECK(c.voxel_size_m == 0.25);
  CHECK(c.local_map.radius_m == 30.0);
  CHECK(c.local_map.min_points == 1);
  CHECK(c.seed == 42);
  CHECK(app::load_config<Sample>("") == Sample{});
}

TEST_CASE("printed YAML reads back to the same config", "[config]") {
  Sample s;
  s.voxel_size_m = 0.1 + 0.2;  // needs 17 digits to round-trip
  s.seed = 18446744073709551615ull;
  s.enabled = false;
  s.method = "smoothness";
  s.gain = 0.3f;
  s.local_map.min_points = 7;
  const std::string yaml = app::to_yaml(s);
  CHECK_THAT(yaml, Contains("# Voxel side [m]. Range [0.01, 10.0].") && Contains("Range [1.0, 500.0]") && Contains("radius_m: 50.0"));
  CHECK_THAT(yaml, Contains("local_map:\n  # Radius [m]."));
  TempDir d;
  write_text(d / "p.yaml", yaml);
  CHECK(app::load_config<Sample>((d / "p.yaml").string()) == s);
}

TEST_CASE("an unknown key names the key, the file, the line and the closest valid key", "[config]") {
  TempDir d;
  write_text(d / "typo.yaml", "voxel_size_m: 0.2\nlocal_map:\n  min_points: 2\n  radius_n: 30\n");
  const std::string f = (d / "typo.yaml").string();
  CHECK_THROWS_AS(app::load_config<Sample>(f), ConfigError);
  CHECK_THROWS_WITH(app::load_config<Sample>(f), Contains(f + ": line 4") &&
                                                     Contains("unknown config key 'local_map.radius_n'") &&
                                                     Contains("did you mean 'local_map.radius_m'"));
  write_text(d / "far.yaml", "zzzzzzzzzzzz: 1\n");
  CHECK_THROWS_WITH(app::load_config<Sample>((d / "far.yaml").string()),
                    Contains("unknown config key 'zzzzzzzzzzzz'") && Contains("valid keys here: voxel_size_m"));
}

TEST_CASE("a wrong type or an out-of-range value is an error naming the key", "[config]") {
  TempDir d;
  auto load = [&](const std::string& text) {
    write_text(d / "x.yaml", text);
    return app::load_config<Sample>((d / "x.yaml").string());
  };
  CHECK_THROWS_WITH(load("voxel_size_m: fast\n"),
                    Contains("x.yaml: line 1") && Contains("'voxel_size_m' must be a number, got 'fast'"));
  CHECK_THROWS_WITH(load("local_map:\n  min_points: 2.5\n"), Contains("'local_map.min_points' must be an integer"));
  CHECK_THROWS_WITH(load("enabled: maybe\n"), Contains("'enabled' must be true or false"));
  CHECK_THROWS_WITH(load("seed: -1\n"), Contains("'seed' must be a non-negative integer"));
  CHECK_THROWS_WITH(load("voxel_size_m: [1, 2]\n"), Contains("'voxel_size_m' must be a single value"));
  CHECK_THROWS_WITH(load("local_map: 3\n"), Contains("'local_map' must be a mapping"));
  CHECK_THROWS_WITH(load("voxel_size_m: 20\n"),
                    Contains("x.yaml") && Contains("'voxel_size_m' = 20 is out of range [0.01, 10]"));
  CHECK_THROWS_WITH(load("voxel_size_m: .nan\n"), Contains("'voxel_size_m'") && Contains("out of range"));
  CHECK_THROWS_WITH(load("local_map:\n  radius_m: 0.5\n"), Contains("'local_map.radius_m' = 0.5 is out of range"));
  CHECK_THROWS_WITH(load("method: watershed\n"), Contains("'method' = 'watershed' is not one of: euclidean smoothness"));
  CHECK_THROWS_WITH(load("voxel_size_m: [1, 2\n"), Contains("x.yaml: line") && Contains("YAML syntax error"));
  CHECK_THROWS_WITH(app::load_config<Sample>((d / "missing.yaml").string()), Contains("missing.yaml: config file not found"));
}

TEST_CASE("overrides with --set apply after the file, with dotted keys, and are checked like the file", "[config]") {
  TempDir d;
  write_text(d / "c.yaml", "voxel_size_m: 0.25\n");
  const auto c = app::load_config<Sample>((d / "c.yaml").string(),
                                          {"local_map.radius_m=12.5", "voxel_size_m=0.5", "method=smoothness"});
  CHECK(c.voxel_size_m == 0.5);
  CHECK(c.local_map.radius_m == 12.5);
  CHECK(c.method == "smoothness");
  CHECK_THROWS_WITH(app::load_config<Sample>("", {"local_map.radius=3"}),
                    Contains("--set local_map.radius=3") && Contains("did you mean 'local_map.radius_m'"));
  CHECK_THROWS_WITH(app::load_config<Sample>("", {"voxel_size_m"}), Contains("expected KEY=VALUE"));
  CHECK_THROWS_WITH(app::load_config<Sample>("", {"voxel_size_m=99"}),
                    Contains("--set voxel_size_m=99") && Contains("out of range"));
}

TEST_CASE("a value out of range is blamed on what set it, not on the last override", "[config]") {
  TempDir d;
  write_text(d / "c.yaml", "method: euclidean\nlocal_map:\n  radius_m: 0.5\n");
  const std::string file = (d / "c.yaml").string();
  // The file's radius is out of range; the --set is innocent.
  CHECK_THROWS_WITH(app::load_config<Sample>(file, {"voxel_size_m=0.5"}),
                    StartsWith(file + ": line 3: config key 'local_map.radius_m' = 0.5 is out of range"));
  // An override that fixes the file's value is accepted; one that breaks it is named.
  CHECK(app::load_config<Sample>(file, {"local_map.radius_m=20"}).local_map.radius_m == 20);
  CHECK_THROWS_WITH(app::load_config<Sample>(file, {"local_map.radius_m=20", "local_map.radius_m=0.2", "method=smoothness"}),
                    StartsWith("--set local_map.radius_m=0.2: config key 'local_map.radius_m'"));
  // Labelled overrides (the shorthand flags of the apps) carry their own name.
  CHECK_THROWS_WITH(app::load_labelled_config<Sample>("", {{"voxel_size_m=-1", "--voxel -1"}}),
                    StartsWith("--voxel -1: config key 'voxel_size_m' = -1 is out of range"));
}

TEST_CASE("values and keys echoed from a config file stay on one line", "[config]") {
  // Found by scripts/fuzz.sh yaml: a plain scalar that runs over lines was echoed as is.
  TempDir d;
  auto load = [&](const std::string& text) {
    write_text(d / "x.yaml", text);
    return app::load_config<Sample>((d / "x.yaml").string());
  };
  CHECK_THROWS_WITH(load("method: euclid\n\n  ean}\n"),
                    Contains("'method' = 'euclid\\nean}' is not one of") && !Contains("\n"));
  CHECK_THROWS_WITH(load("voxel_size_m: \"a\\nb\\tc\"\n"), Contains("got 'a\\nb\\tc'") && !Contains("\n"));
  CHECK_THROWS_WITH(load("\"a\\nkey\": 1\n"), Contains("unknown config key 'a\\nkey'") && !Contains("\n"));
  CHECK(app::printable(std::string(100, 'x'), 10) == "xxxxxxxxxx...");
  CHECK(app::printable("tab\there\x7f") == "tab\\there\\x7f");
}

TEST_CASE("closest_key suggests typos only", "[config]") {
  CHECK(app::closest_key("voxel_sise", {"voxel_size", "radius"}) == "voxel_size");
  CHECK(app::closest_key("qqqqqqqq", {"voxel_size", "radius"}).empty());
  CHECK(app::format_double(0.1) == "0.1");
  CHECK(app::format_double(3) == "3.0");
  CHECK(app::format_double(1e-7) == "1e-07");
}

TEST_CASE("an app's --print-config output is a config file it accepts", "[config][app][e2e]") {
  TempDir d;
  const std::string app = test::app_path("segmap-kitti-info");
  const auto printed = test::run_command(app + " --print-config --set drop_nonfinite=false");
  REQUIRE(printed.exit_code == 0);
  CHECK_THAT(printed.output, Contains("drop_nonfinite: false"));
  write_text(d / "p.yaml", printed.output);
  const auto again = test::run_command(app + " --config " + (d / "p.yaml").string() + " --print-config");
  REQUIRE(again.exit_code == 0);
  CHECK(again.output == printed.output);
  const auto typo = test::run_command(app + " --set drop_nonfinit=true --print-config");
  CHECK(typo.exit_code == 1);
  CHECK_THAT(typo.output, Contains("segmap-kitti-info: error:") && Contains("did you mean 'drop_nonfinite'"));
  const auto missing = test::run_command(app);
  CHECK(missing.exit_code == 1);
  CHECK_THAT(missing.output, Contains("no scans given: use --kitti DIR, --scans DIR or --bag FILE"));
  const auto help = test::run_command(app + " --help");
  CHECK(help.exit_code == 0);
  CHECK_THAT(help.output, Contains("--config") && Contains("--verbose") && Contains("--print-config"));
}
