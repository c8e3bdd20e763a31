// The bad-input matrix: mutations of small valid inputs, generated from each input kind's format and
// invariants (segmap/app/input_catalogue.hpp), each run through every program that reads that kind.
//
// A mutation knows what it should get: accepted (the input is still valid), counted (a Counted
// invariant), or refused for one of the invariants it breaks. Where the answer depends on the bytes
// (a truncated text file, random data) a slow oracle of the format decides it, written here from the
// invariants' rules, not from the readers. Each run is classified:
//   refused-clearly  exit non-zero, no file under the output path, one "error:" line that names the
//                    broken file (or key or flag) and carries the cause of an expected invariant, in
//                    printable bytes
//   counted          exit 0 with a warning that carries the counted invariant's cause
//   accepted         exit 0 for a valid input
// and anything else fails the test: silent acceptance, a refusal of a valid input, a late refusal
// (after output was written or progress shown), a wrong cause, unescaped bytes, a signal.
//
// SEGMAP_BAD_INPUT_LONG=1 runs the long mode: every line and field of the text files, more offsets.

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <functional>
#include <limits>
#include <map>
#include <mutex>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include <catch2/catch.hpp>

#include "segmap/app/input_catalogue.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/io/kitti.hpp"
#include "test_support.hpp"

using namespace segmap;
namespace fs = std::filesystem;

namespace {

constexpr std::size_t kFrames = 6;
constexpr std::size_t kPointStride = 20;  // every 20th return of the tiny drive's scans

bool long_mode() {
  const char* v = std::getenv("SEGMAP_BAD_INPUT_LONG");
  return v && *v && std::string(v) != "0";
}

// ---------------------------------------------------------------------------------------------
// Expectations and oracles

enum class Expect { Accept, Count, Refuse, Either };  // Either: a program may need what is missing

struct Expectation {
  Expect expect = Expect::Accept;
  std::vector<std::string> invariants;  // Count / Refuse: one of these (their causes)
};
Expectation accept() { return {Expect::Accept, {}}; }
Expectation refuse(std::vector<std::string> ids) { return {Expect::Refuse, std::move(ids)}; }
Expectation count(std::string id) { return {Expect::Count, {std::move(id)}}; }

std::vector<std::string> split_lines(const std::string& text) {
  std::vector<std::string> lines;
  std::string l;
  std::istringstream in(text);
  while (std::getline(in, l)) {
    if (!l.empty() && l.back() == '\r') l.pop_back();
    lines.push_back(l);
  }
  while (!lines.empty() && lines.back().find_first_not_of(" \t") == std::string::npos) lines.pop_back();
  return lines;
}
std::vector<std::string> tokens(const std::string& line) {
  std::vector<std::string> t;
  std::istringstream in(line);
  std::string w;
  while (in >> w) t.push_back(w);
  return t;
}
// A token is a number when strtod takes all of it without overflow.
bool number(const std::string& tok, double& x) {
  char* end = nullptr;
  errno = 0;
  x = std::strtod(tok.c_str(), &end);
  return end != tok.c_str() && *end == '\0' && errno != ERANGE;
}
// The rule of a rigid transform, written out: orthonormal to 1e-4, det +1, translation at most 1e7 m.
bool rigid(const std::vector<double>& v) {
  for (double x : v)
    if (!std::isfinite(x)) return false;
  double R[3][3], t[3];
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) R[r][c] = v[4 * r + c];
    t[r] = v[4 * r + 3];
  }
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      double d = 0;
      for (int k = 0; k < 3; ++k) d += R[k][i] * R[k][j];
      if (std::abs(d - (i == j ? 1.0 : 0.0)) > 1e-4) return false;
    }
  const double det = R[0][0] * (R[1][1] * R[2][2] - R[1][2] * R[2][1]) -
                     R[0][1] * (R[1][0] * R[2][2] - R[1][2] * R[2][0]) +
                     R[0][2] * (R[1][0] * R[2][1] - R[1][1] * R[2][0]);
  return det > 0 && std::sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]) <= 1e7;
}

// Poses (KITTI, 12 numbers a line): the first broken rule in file order, then the count.
Expectation oracle_poses(const std::string& text, std::size_t frames, const std::string& prefix = "poses") {
  auto lines = split_lines(text);
  if (prefix == "trajectory")  // a trajectory file may hold comments (TUM's) and blank lines
    lines.erase(std::remove_if(lines.begin(), lines.end(),
                               [](const std::string& l) {
                                 const auto f = l.find_first_not_of(" \t");
                                 return f == std::string::npos || l[f] == '#';
                               }),
                lines.end());
  for (const std::string& line : lines) {
    std::vector<double> v;
    for (const std::string& t : tokens(line)) {
      double x;
      if (!number(t, x)) return refuse({prefix == "poses" ? "poses.number" : "trajectory.number"});
      v.push_back(x);
    }
    if (v.size() != 12) return refuse({prefix == "poses" ? "poses.twelve" : "trajectory.count"});
    for (double x : v)
      if (!std::isfinite(x)) return refuse({prefix == "poses" ? "poses.finite" : "trajectory.finite"});
    if (!rigid(v)) return refuse({prefix == "poses" ? "poses.rigid" : "trajectory.rigid"});
  }
  if (prefix == "trajectory" && lines.empty()) return refuse({"trajectory.nonempty"});
  if (lines.size() < frames) return refuse({prefix == "poses" ? "poses.count" : "folder.count"});
  if (prefix == "trajectory" && lines.size() != frames) return refuse({"folder.count"});
  return accept();
}

// times.txt: one finite number a line, strictly increasing, one a scan.
Expectation oracle_times(const std::string& text, std::size_t frames, bool folder = false) {
  const auto lines = split_lines(text);
  double last = -std::numeric_limits<double>::infinity();
  bool first = true;
  for (const std::string& line : lines) {
    const auto t = tokens(line);
    std::vector<double> v;
    for (const std::string& w : t) {
      double x;
      if (!number(w, x)) return refuse({folder ? "folder.times" : "times.number", "times.number"});
      v.push_back(x);
    }
    if (v.size() != 1 || !std::isfinite(v[0])) return refuse({folder ? "folder.times" : "times.one", "times.one"});
    if (!first && !(v[0] > last)) return refuse({folder ? "folder.times" : "times.increasing", "times.increasing"});
    last = v[0];
    first = false;
  }
  if (folder ? lines.size() != frames : lines.size() < frames) return refuse({folder ? "folder.count" : "times.count"});
  return accept();
}

// calib.txt: "KEY: numbers" lines; Tr (required) and P0..P3 with 12 finite numbers, Tr rigid.
Expectation oracle_calib(const std::string& text) {
  bool tr = false;
  for (const std::string& line : split_lines(text)) {
    if (line.find_first_not_of(" \t") == std::string::npos) continue;
    const auto colon = line.find(':');
    if (colon == std::string::npos) return refuse({"calib.format"});
    std::string key = line.substr(0, colon);
    key.erase(0, key.find_first_not_of(" \t"));
    key.erase(key.find_last_not_of(" \t") + 1);
    std::vector<double> v;
    for (const std::string& w : tokens(line.substr(colon + 1))) {
      double x;
      if (!number(w, x)) return refuse({"calib.number"});
      v.push_back(x);
    }
    const bool is_p = key.size() == 2 && key[0] == 'P' && key[1] >= '0' && key[1] <= '3';
    if (key != "Tr" && !is_p) continue;
    if (v.size() != 12) return refuse({"calib.twelve"});
    for (double x : v)
      if (!std::isfinite(x)) return refuse({"calib.finite"});
    if (key == "Tr") {
      if (!rigid(v)) return refuse({"calib.rigid"});
      tr = true;
    }
  }
  return tr ? accept() : refuse({"calib.tr"});
}

// A scan's bytes against its label file's record count (0 when it has none).
Expectation oracle_scan(const std::string& bytes, std::size_t labels) {
  if (bytes.size() % 16 != 0) return refuse({"scan.size"});
  const std::size_t n = bytes.size() / 16;
  if (labels != 0 && labels != n) return refuse({"labels.count"});
  if (n == 0) return labels ? refuse({"labels.count"}) : count("scan.nonempty");
  std::size_t usable = 0, nonfinite = 0, far = 0;
  for (std::size_t i = 0; i < n; ++i) {
    float p[4];
    std::memcpy(p, bytes.data() + 16 * i, 16);
    if (!(std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]) && std::isfinite(p[3]))) ++nonfinite;
    else if (std::abs(p[0]) > 1e4f || std::abs(p[1]) > 1e4f || std::abs(p[2]) > 1e4f) ++far;
    else ++usable;
  }
  if (usable == 0) return count("scan.some_finite");
  if (nonfinite > 0 && far > 0) return {Expect::Count, {"scan.finite", "scan.plausible"}};
  if (nonfinite > 0) return count("scan.finite");
  if (far > 0) return count("scan.plausible");
  return accept();
}

// ---------------------------------------------------------------------------------------------
// Mutations

struct Mutation {
  std::string kind;  // the input kind, for the counts
  std::string name;
  std::string names;  // what the error line must name: a file name, a key, a flag
  Expectation expected;
  std::function<void(const fs::path& root)> apply;
  /// One of many mutations of the same field reader: outside the long mode it runs through one of the
  /// programs (rotating), not all of them.
  bool sampled = false;
};

void put(const fs::path& f, const std::string& bytes) {
  fs::remove_all(f);
  io::write_file_atomic(f, bytes);
}

// Text mutations of one numeric field.
struct FieldValue {
  const char* label;
  std::function<std::string(const std::string& old)> value;
};
const std::vector<FieldValue>& field_values() {
  static const std::vector<FieldValue> v = {
      {"nan", [](const std::string&) { return "nan"; }},
      {"inf", [](const std::string&) { return "inf"; }},
      {"-inf", [](const std::string&) { return "-inf"; }},
      {"negative", [](const std::string& o) { return o.size() && o[0] == '-' ? o.substr(1) : "-" + o; }},
      {"zero", [](const std::string&) { return "0"; }},
      {"huge", [](const std::string&) { return "1e300"; }},
      {"overflow", [](const std::string&) { return "1e999"; }},
      {"word", [](const std::string&) { return "abc"; }},
  };
  return v;
}

std::string set_field(const std::string& text, std::size_t line, std::size_t field, const std::string& value,
                      std::size_t skip_tokens = 0) {
  std::istringstream in(text);
  std::string out, l;
  for (std::size_t i = 0; std::getline(in, l); ++i) {
    if (i == line) {
      auto t = tokens(l);
      if (field + skip_tokens < t.size()) t[field + skip_tokens] = value;
      l.clear();
      for (const auto& w : t) l += (l.empty() ? "" : " ") + w;
    }
    out += l + "\n";
  }
  return out;
}
std::string edit_lines(const std::string& text, const std::function<void(std::vector<std::string>&)>& f) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  std::string l;
  while (std::getline(in, l)) lines.push_back(l);
  f(lines);
  std::string out;
  for (const auto& x : lines) out += x + "\n";
  return out;
}

std::string random_bytes(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::string s(n, '\0');
  for (char& c : s) c = static_cast<char>(rng() & 0xff);
  return s;
}

// Generic mutations of any file: zero length, truncations, random bytes, a folder in its place, a
// foreign file; `oracle` decides what each resulting content should get.
void file_mutations(std::vector<Mutation>& out, const std::string& kind, const fs::path& root, const std::string& rel,
                    const std::function<Expectation(const std::string&)>& oracle,
                    const std::vector<std::pair<std::string, std::string>>& foreign) {
  const std::string good = io::read_file(root / rel);
  const std::string file = fs::path(rel).filename().string();
  std::vector<std::size_t> cuts = {0, 1, 3, 5, 13, good.size() / 3, good.size() / 2, good.size() - 1};
  if (long_mode())
    for (std::size_t c = 7; c < good.size(); c += std::max<std::size_t>(1, good.size() / 23)) cuts.push_back(c);
  std::sort(cuts.begin(), cuts.end());
  cuts.erase(std::unique(cuts.begin(), cuts.end()), cuts.end());
  for (std::size_t c : cuts) {
    if (c >= good.size()) continue;
    const std::string cut = good.substr(0, c);
    out.push_back({kind, rel + " cut to " + std::to_string(c) + " bytes", file, oracle(cut),
                   [rel, cut](const fs::path& r) { put(r / rel, cut); }});
  }
  for (unsigned seed : {1u, 2u}) {
    const std::string junk = random_bytes(good.size(), seed);
    out.push_back({kind, rel + " random bytes (seed " + std::to_string(seed) + ")", file, oracle(junk),
                   [rel, junk](const fs::path& r) { put(r / rel, junk); }});
  }
  out.push_back({kind, rel + " a folder in its place", file, refuse({"file.regular", "scan.regular", "labels.regular", "calib.regular",
                                                                      "folder.regular", "bag.readable", "model.torchscript"}),
                 [rel](const fs::path& r) {
                   fs::remove_all(r / rel);
                   fs::create_directories(r / rel);
                 }});
  for (const auto& [what, bytes] : foreign)
    out.push_back({kind, rel + " replaced by " + what, file, oracle(bytes),
                   [rel, bytes = bytes](const fs::path& r) { put(r / rel, bytes); }});
}

// Field mutations of a whitespace-separated numeric text file (poses, times, calib, trajectory).
void field_mutations(std::vector<Mutation>& out, const std::string& kind, const fs::path& root, const std::string& rel,
                     const std::vector<std::size_t>& lines, std::size_t skip_tokens,
                     const std::function<Expectation(const std::string&)>& oracle) {
  const std::string good = io::read_file(root / rel);
  const auto all = split_lines(good);
  const std::string file = fs::path(rel).filename().string();
  for (std::size_t line : lines) {
    if (line >= all.size()) continue;
    const auto toks = tokens(all[line]);
    for (std::size_t f = 0; f + skip_tokens < toks.size(); ++f)
      for (const FieldValue& fv : field_values()) {
        const std::string text = set_field(good, line, f, fv.value(toks[f + skip_tokens]), skip_tokens);
        out.push_back({kind, rel + ":" + std::to_string(line + 1) + " field " + std::to_string(f + 1) + " = " + fv.label,
                       file, oracle(text), [rel, text](const fs::path& r) { put(r / rel, text); }, true});
      }
  }
  struct Edit {
    const char* what;
    std::function<void(std::vector<std::string>&)> f;
  };
  const std::vector<Edit> edits = {
      {"lines 2 and 3 swapped", [](auto& l) { if (l.size() > 2) std::swap(l[1], l[2]); }},
      {"line 3 twice", [](auto& l) { if (l.size() > 2) l.insert(l.begin() + 2, l[2]); }},
      {"line 3 removed", [](auto& l) { if (l.size() > 2) l.erase(l.begin() + 2); }},
      {"last line removed", [](auto& l) { if (!l.empty()) l.pop_back(); }},
      {"a blank line inside", [](auto& l) { if (l.size() > 2) l.insert(l.begin() + 2, ""); }},
      {"a comment line", [](auto& l) { l.insert(l.begin(), "# comment"); }},
      {"CRLF line ends", [](auto& l) { for (auto& x : l) x += "\r"; }},
      {"an extra number on line 2", [](auto& l) { if (l.size() > 1) l[1] += " 7"; }},
      {"a control byte in line 2", [](auto& l) { if (l.size() > 1) l[1] += " \x1b[31m\x07"; }},
  };
  for (const Edit& e : edits) {
    const std::string text = edit_lines(good, e.f);
    out.push_back({kind, rel + " " + e.what, file, oracle(text), [rel, text](const fs::path& r) { put(r / rel, text); }});
  }
}

// ---------------------------------------------------------------------------------------------
// Programs

struct Program {
  std::string name;  // for the counts
  std::function<std::string(const fs::path& input, const fs::path& out)> command;
};

std::string app(const std::string& name) { return test::app_path(name) + " "; }
const std::string kDatasetConfig = SEGMAP_SOURCE_DIR "/configs/dataset/sim.yaml";
const std::string kLocalizeConfig = SEGMAP_SOURCE_DIR "/configs/localize/sim.yaml";

// Every program that reads a drive, given its source arguments.
std::vector<Program> drive_programs(const std::function<std::string(const fs::path&)>& source) {
  return {
      {"segmap-kitti-info", [source](const fs::path& in, const fs::path&) { return app("segmap-kitti-info") + source(in); }},
      {"segmap-segment",
       [source](const fs::path& in, const fs::path& out) {
         return app("segmap-segment") + source(in) + " --quiet --out " + (out / "tracks.ply").string();
       }},
      {"segmap-dataset extract",
       [source](const fs::path& in, const fs::path& out) {
         return app("segmap-dataset") + "extract " + source(in) + " --config " + kDatasetConfig + " --out " +
                (out / "d.h5").string();
       }},
      {"segmap-localize",
       [source](const fs::path& in, const fs::path& out) {
         return app("segmap-localize") + source(in) + " --descriptor eigen --config " + kLocalizeConfig +
                " --mode online --no-plots --no-viewer --out " + (out / "loc").string();
       }},
      {"segmap-odometry",
       [source](const fs::path& in, const fs::path& out) {
         return app("segmap-odometry") + source(in) + " --no-plots --out " + (out / "odo").string();
       }},
      {"segmap-convert",
       [source](const fs::path& in, const fs::path& out) {
         return app("segmap-convert") + source(in) + " --to pcd --out " + (out / "pcd").string();
       }},
  };
}

// ---------------------------------------------------------------------------------------------
// Running and classifying

struct Case {
  const Mutation* mutation;
  const Program* program;
  fs::path valid;  // the valid input the mutation applies to (copied)
};

struct Outcome {
  std::string cls;  // refused-clearly, counted, accepted; or a failure
  bool failure = false;
  std::string detail;
};

bool printable_line(const std::string& l) {
  return std::all_of(l.begin(), l.end(), [](char c) {
    const auto u = static_cast<unsigned char>(c);
    return u >= 0x20 && u < 0x7f;
  });
}

std::vector<std::string> causes_of(const std::vector<std::string>& ids) {
  std::vector<std::string> out;
  for (const std::string& id : ids) {
    const std::string c = policy::invariant(id).cause;
    for (std::size_t a = 0, b; a <= c.size(); a = b + 1) {
      b = c.find('|', a);
      if (b == std::string::npos) b = c.size();
      out.push_back(c.substr(a, b - a));
    }
  }
  return out;
}

std::size_t files_under(const fs::path& dir) {
  std::size_t n = 0;
  std::error_code ec;
  if (!fs::exists(dir, ec)) return 0;
  for (auto it = fs::recursive_directory_iterator(dir, ec); it != fs::recursive_directory_iterator(); it.increment(ec))
    if (!ec && it->is_regular_file(ec)) ++n;
  return n;
}

Outcome classify(const Mutation& m, const test::CommandResult& r, const fs::path& out) {
  const auto lines = split_lines(r.output);
  std::vector<std::string> errors, warnings;
  bool progress = false;
  for (const auto& l : lines) {
    if (l.find(": error: ") != std::string::npos) errors.push_back(l);
    if (l.find(": warning: ") != std::string::npos) warnings.push_back(l);
    if (l.find(" ETA ") != std::string::npos) progress = true;
  }
  const Expect e = m.expected.expect;
  if (r.exit_code < 0 || r.exit_code >= 128 || r.output.find("Sanitizer") != std::string::npos ||
      r.output.find("terminate called") != std::string::npos)
    return {"crash", true, "exit " + std::to_string(r.exit_code)};
  if (r.exit_code == 0) {
    if (e == Expect::Accept || e == Expect::Either) return {"accepted", false, ""};
    if (e == Expect::Count) {
      for (const auto& w : warnings)
        for (const auto& c : causes_of(m.expected.invariants))
          if (w.find(c) != std::string::npos) return {"counted", false, ""};
      return {"silent acceptance (no warning of the count)", true, ""};
    }
    return {"silent acceptance", true, ""};
  }
  // Refused: clearly?
  if (errors.size() != 1) return {"not one error line", true, std::to_string(errors.size()) + " error lines"};
  const std::string& err = errors.front();
  if (!printable_line(err)) return {"unescaped bytes", true, err};
  if (files_under(out) > 0 || progress) return {"late refusal", true, err};
  if (err.find(m.names) == std::string::npos) return {"does not name " + m.names, true, err};
  if (e == Expect::Accept) {
    for (const auto& c : causes_of({"config.relations"}))
      if (err.find(c) != std::string::npos) return {"refused-clearly", false, ""};  // valid alone, not with the rest
    return {"refused a valid input", true, err};
  }
  if (e == Expect::Count) return {"refused a counted input", true, err};
  if (e == Expect::Either) return {"refused-clearly", false, ""};
  for (const auto& c : causes_of(m.expected.invariants))
    if (err.find(c) != std::string::npos) return {"refused-clearly", false, ""};
  return {"wrong cause", true, err};
}

// Every mutation through every program (a sampled one through two of them outside the long mode).
std::vector<Case> cross(const std::vector<Mutation>& mutations, const std::vector<Program>& programs, const fs::path& valid) {
  std::vector<Case> cases;
  for (std::size_t i = 0; i < mutations.size(); ++i)
    for (std::size_t k = 0; k < programs.size(); ++k) {
      if (mutations[i].sampled && !long_mode() && k != i % programs.size()) continue;
      cases.push_back({&mutations[i], &programs[k], valid});
    }
  return cases;
}

// Copies the valid input (a folder tree or a file) for one case.
void copy_input(const fs::path& from, const fs::path& to) {
  fs::create_directories(to);
  fs::copy(from, to, fs::copy_options::recursive);
}

struct Result {
  std::string kind, mutation, program;
  Outcome outcome;
  std::string command, output;
};

std::vector<Result> run_cases(const std::vector<Case>& cases, const fs::path& work) {
  std::vector<Result> results(cases.size());
  std::atomic<std::size_t> next{0};
  const unsigned workers = 3;
  auto worker = [&]() {
    for (std::size_t i; (i = next++) < cases.size();) {
      const Case& c = cases[i];
      const fs::path dir = work / ("case" + std::to_string(i));
      const fs::path in = dir / "in", out = dir / "out";
      copy_input(c.valid, in);
      c.mutation->apply(in);
      const std::string cmd = c.program->command(in, out);
      const auto r = test::run_command(cmd);
      results[i] = {c.mutation->kind, c.mutation->name, c.program->name, classify(*c.mutation, r, out), cmd, r.output};
      std::error_code ec;
      fs::remove_all(dir, ec);
    }
  };
  std::vector<std::thread> pool;
  for (unsigned w = 0; w < workers; ++w) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  return results;
}

void report(const std::vector<Result>& results, const std::string& title) {
  std::map<std::pair<std::string, std::string>, std::map<std::string, std::size_t>> table;
  std::map<std::string, std::size_t> totals;
  for (const auto& r : results) {
    table[{r.kind, r.program}][r.outcome.cls]++;
    totals[r.outcome.cls]++;
  }
  std::ostringstream os;
  os << "bad-input matrix, " << title << ": " << results.size() << " cases\n";
  for (const auto& [key, counts] : table) {
    os << "  " << key.first << " x " << key.second << ":";
    for (const auto& [cls, n] : counts) os << " " << cls << " " << n;
    os << "\n";
  }
  os << "  total:";
  for (const auto& [cls, n] : totals) os << " " << cls << " " << n;
  std::printf("%s\n", os.str().c_str());
  std::fflush(stdout);
}

void check_results(const std::vector<Result>& results) {
  std::size_t failures = 0;
  for (const auto& r : results)
    if (r.outcome.failure && ++failures <= 40) {
      INFO(r.kind << " / " << r.mutation << " / " << r.program << ": " << r.outcome.cls << "\n" << r.outcome.detail
                  << "\n$ " << r.command << "\n" << r.output.substr(0, 2000));
      CHECK(false);
    }
  CHECK(failures == 0);
}

// ---------------------------------------------------------------------------------------------
// The valid inputs

// The first kFrames scans of the tiny drive, every kPointStride-th return, with their labels; the
// calibration; times and poses cut to the scans.
void make_drive(const fs::path& to) {
  const fs::path from = SEGMAP_SIM_TINY;
  const auto seq = io::KittiSequence::open(from, "00");
  io::KittiWriter w(to, "00");
  w.write_calibration(seq.calibration());
  std::vector<double> times;
  PoseList poses;
  for (std::size_t f = 0; f < kFrames; ++f) {
    const io::Scan s = seq.read_scan(f);
    PointCloud pts;
    std::vector<PointLabel> labels;
    for (std::size_t i = 0; i < s.points.size(); i += kPointStride) {
      pts.push_back(s.points[i]);
      labels.push_back(s.labels[i]);
    }
    w.write_scan(f, pts);
    w.write_labels(f, labels);
    times.push_back(seq.time(f));
    poses.push_back(seq.pose_cam0(f));
  }
  w.write_times(times);
  w.write_poses(poses);
}

std::string scan_rel(std::size_t f) { return "sequences/00/velodyne/" + io::frame_name(f) + ".bin"; }
std::string label_rel(std::size_t f) { return "sequences/00/labels/" + io::frame_name(f) + ".label"; }

std::vector<Mutation> drive_mutations(const fs::path& drive) {
  std::vector<Mutation> m;
  const std::string scan2 = scan_rel(2), label2 = label_rel(2);
  const std::string scan_bytes = io::read_file(drive / scan2);
  const std::size_t n = scan_bytes.size() / 16;
  const std::string poses_text = io::read_file(drive / "poses/00.txt");
  const std::string times_text = io::read_file(drive / "sequences/00/times.txt");
  const std::string label_bytes = io::read_file(drive / label2);

  // Scans: every generic mutation, judged with the label file kept; then the same without it.
  file_mutations(m, "scan", drive, scan2, [n](const std::string& b) { return oracle_scan(b, n); },
                 {{"its label file", label_bytes}, {"the poses file", poses_text}});
  auto with_values = [&](const char* what, const std::function<void(std::string&)>& f) {
    std::string b = scan_bytes;
    f(b);
    m.push_back({"scan", scan2 + " " + what, "000002.bin", oracle_scan(b, n), [scan2, b](const fs::path& r) { put(r / scan2, b); }});
  };
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  auto set = [](std::string& b, std::size_t rec, int field, float v) { std::memcpy(&b[16 * rec + 4 * field], &v, 4); };
  for (int field = 0; field < 4; ++field) {
    const std::string f = std::to_string(field);
    with_values(("NaN in field " + f + " of record 0").c_str(), [&](std::string& b) { set(b, 0, field, nan); });
    with_values(("inf in field " + f + " of the last record").c_str(), [&](std::string& b) { set(b, n - 1, field, inf); });
    with_values(("-inf in field " + f + " of record 5").c_str(), [&](std::string& b) { set(b, 5, field, -inf); });
    with_values(("1e30 in field " + f + " of record 3").c_str(), [&](std::string& b) { set(b, 3, field, 1e30f); });
    with_values(("zero in field " + f + " of record 4").c_str(), [&](std::string& b) { set(b, 4, field, 0.f); });
    with_values(("negated field " + f + " of record 6").c_str(), [&](std::string& b) {
      float v;
      std::memcpy(&v, &b[16 * 6 + 4 * field], 4);
      set(b, 6, field, -v);
    });
  }
  with_values("every return NaN", [&](std::string& b) {
    for (std::size_t i = 0; i < n; ++i) set(b, i, 0, nan);
  });
  for (const char* what : {"empty", "half its records"}) {
    const std::string cut = std::string(what) == "empty" ? "" : scan_bytes.substr(0, 16 * (n / 2));
    m.push_back({"scan", scan2 + " " + what + ", its label file removed", "000002.bin", oracle_scan(cut, 0),
                 [scan2, label2, cut](const fs::path& r) {
                   put(r / scan2, cut);
                   fs::remove(r / label2);
                 }});
  }
  m.push_back({"scan", "a folder named like a scan", "000009.bin", refuse({"scan.regular"}),
               [](const fs::path& r) { fs::create_directories(r / scan_rel(9)); }});
  m.push_back({"scan", "a broken link named like a scan", "000003.bin", refuse({"scan.regular"}), [](const fs::path& r) {
                 fs::remove(r / scan_rel(3));
                 fs::create_symlink(r / "nowhere.bin", r / scan_rel(3));
               }});
  m.push_back({"scan", "a scan beyond the poses and times", "000006", refuse({"poses.count", "times.count"}),
               [](const fs::path& r) {
                 fs::copy_file(r / scan_rel(5), r / scan_rel(kFrames));
                 fs::copy_file(r / label_rel(5), r / label_rel(kFrames));
               }});
  m.push_back({"scan", "a scan removed (an extract of some frames)", "", accept(), [](const fs::path& r) {
                 fs::remove(r / scan_rel(3));
                 fs::remove(r / label_rel(3));
               }});
  m.push_back({"sequence", "a segmap-simulate run stamp without its completion marker", "segmap-simulate did not finish",
               refuse({"sequence.simulation_complete"}),
               [](const fs::path& r) { test::write_text(r / "sequences/00" / io::kSimulateStampFile, "# segmap-simulate run stamp\n"); }});
  m.push_back({"sequence", "a run stamp whose motion_distortion is not a boolean", io::kSimulateStampFile,
               refuse({"sequence.stamp_distortion"}), [](const fs::path& r) {
                 const std::string stamp = "# segmap-simulate run stamp\nsensor:\n  motion_distortion: maybe\x1b[0m\n";
                 test::write_text(r / "sequences/00" / io::kSimulateStampFile, stamp);
                 test::write_text(r / "sequences/00" / io::kSimulateDoneFile, stamp);
               }});
  m.push_back({"scan", "every scan removed", "velodyne", refuse({"sequence.folder"}), [](const fs::path& r) {
                 for (std::size_t f = 0; f < kFrames; ++f) fs::remove(r / scan_rel(f));
               }});

  // Labels: a regular file of one uint32 a record.
  file_mutations(m, "labels", drive, label2,
                 [n](const std::string& b) {
                   if (b.size() % 4 != 0) return refuse({"labels.size"});
                   return b.size() / 4 == n ? accept() : refuse({"labels.count"});
                 },
                 {{"its scan", scan_bytes}, {"the times file", times_text}});
  m.push_back({"labels", label2 + " with one label more", "000002.label", refuse({"labels.count"}),
               [label2, label_bytes](const fs::path& r) { put(r / label2, label_bytes + std::string(4, '\0')); }});

  // Poses, times, calibration: their fields and lines, and the generic mutations.
  const std::vector<std::size_t> lines = long_mode() ? std::vector<std::size_t>{0, 1, 2, 3, 4, 5} : std::vector<std::size_t>{2};
  auto poses = [](const std::string& t) { return oracle_poses(t, kFrames); };
  field_mutations(m, "poses", drive, "poses/00.txt", lines, 0, poses);
  file_mutations(m, "poses", drive, "poses/00.txt", poses, {{"times.txt", times_text}});
  auto times = [](const std::string& t) { return oracle_times(t, kFrames); };
  field_mutations(m, "times", drive, "sequences/00/times.txt", long_mode() ? lines : std::vector<std::size_t>{0, 3, 5}, 0,
                  times);
  file_mutations(m, "times", drive, "sequences/00/times.txt", times, {{"the poses file", poses_text}});
  const std::string calib = "sequences/00/calib.txt";
  const std::size_t tr_line = split_lines(io::read_file(drive / calib)).size() - 1;
  field_mutations(m, "calib", drive, calib, long_mode() ? std::vector<std::size_t>{0, 1, 2, 3, tr_line} : std::vector<std::size_t>{tr_line},
                  1, oracle_calib);
  file_mutations(m, "calib", drive, calib, oracle_calib, {{"the poses file", poses_text}});
  for (const char* f : {"poses/00.txt", "sequences/00/times.txt"})
    m.push_back({"file", std::string(f) + " removed", fs::path(f).filename().string(), {Expect::Either, {}},
                 [f](const fs::path& r) { fs::remove(r / f); }});
  m.push_back({"file", "calib.txt removed", "calib.txt", refuse({"file.exists"}),
               [calib](const fs::path& r) { fs::remove(r / calib); }});
  for (const char* f : {"poses/00.txt", "sequences/00/times.txt", "sequences/00/calib.txt"})
    m.push_back({"file", std::string(f) + " a broken link", fs::path(f).filename().string(),
                 refuse({"file.regular"}),
                 [f](const fs::path& r) {
                   fs::remove(r / f);
                   fs::create_symlink(r / "nowhere.txt", r / f);
                 }});
  return m;
}

// The valid input passes every program (what "no output" and "refused" are measured against), then
// every mutation runs through them.
std::vector<Result> run_matrix(const std::vector<Mutation>& mutations, const std::vector<Program>& programs,
                               const fs::path& valid, const fs::path& work) {
  for (const Program& p : programs) {
    const fs::path out = work / "valid-out";
    const auto r = test::run_command(p.command(valid, out));
    INFO(p.command(valid, out) << "\n" << r.output);
    REQUIRE(r.exit_code == 0);
    fs::remove_all(out);
  }
  return run_cases(cross(mutations, programs, valid), work / "cases");
}

}  // namespace

TEST_CASE("bad-input matrix: every mutation of a KITTI drive through every program that reads drives",
          "[bad_input][matrix][app][e2e]") {
  test::TempDir t("segmap-matrix-drive");
  const fs::path valid = t / "valid";
  make_drive(valid);
  const auto programs = drive_programs([](const fs::path& in) { return "--kitti " + in.string(); });
  const auto mutations = drive_mutations(valid);
  const auto results = run_matrix(mutations, programs, valid, t / "work");
  report(results, "KITTI drive (" + std::to_string(mutations.size()) + " mutations x " + std::to_string(programs.size()) +
                      " programs)");
  check_results(results);
}

namespace {

// ---------------------------------------------------------------------------------------------
// YAML configs: mutations generated from each program's own --print-config (its fields, their
// documented ranges and options), read back with --print-config.

struct Leaf {
  std::size_t line = 0;  // in the printed config
  std::string indent, key, value, doc;
};

std::vector<Leaf> config_leaves(const std::vector<std::string>& lines) {
  std::vector<Leaf> leaves;
  std::string doc;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const std::string& l = lines[i];
    const auto first = l.find_first_not_of(' ');
    if (first == std::string::npos) continue;
    if (l[first] == '#') {
      doc = l.substr(first + 1);
      continue;
    }
    const auto colon = l.find(": ");
    if (colon != std::string::npos) leaves.push_back({i, l.substr(0, first), l.substr(first, colon - first), l.substr(colon + 2), doc});
    else if (l.back() == ':') leaves.push_back({i, l.substr(0, first), l.substr(first, l.size() - 1 - first), "", doc});  // a section
    doc.clear();
  }
  return leaves;
}

struct Range {
  double lo = -std::numeric_limits<double>::infinity(), hi = std::numeric_limits<double>::infinity();
};
Range range_of(const std::string& doc) {
  Range r;
  const auto p = doc.find("Range [");
  if (p != std::string::npos) std::sscanf(doc.c_str() + p, "Range [%lf, %lf]", &r.lo, &r.hi);
  return r;
}
std::vector<std::string> options_of(const std::string& doc) {
  std::vector<std::string> o;
  const auto p = doc.find("One of:");
  if (p == std::string::npos) return o;
  std::istringstream in(doc.substr(p + 7));
  std::string w;
  while (in >> w) o.push_back(w);
  return o;
}

bool integer_text(const std::string& v) {
  return !v.empty() && std::all_of(v.begin() + (v[0] == '-' ? 1 : 0), v.end(), [](char c) { return c >= '0' && c <= '9'; });
}

// What `value` written for this leaf should get.
Expectation config_oracle(const Leaf& leaf, const std::string& value) {
  const std::string& old = leaf.value;
  if (value.size() && value[0] == '[') return refuse({"config.type"});
  if (old == "true" || old == "false") {
    for (const char* b : {"true", "false", "yes", "no", "on", "off", "y", "n", "True", "False", "TRUE", "FALSE", "Yes", "No",
                          "ON", "OFF", "Y", "N", "On", "Off"})
      if (value == b) return accept();
    return refuse({"config.type"});
  }
  if (old.size() && old[0] == '"') {
    const auto opts = options_of(leaf.doc);
    if (opts.empty()) return accept();
    std::string v = value;
    if (v.size() >= 2 && v.front() == '"') v = v.substr(1, v.size() - 2);
    return std::find(opts.begin(), opts.end(), v) != opts.end() ? accept() : refuse({"config.range"});
  }
  const Range r = range_of(leaf.doc);
  double x;
  const bool is_int = integer_text(old);
  if (is_int) {
    if (!integer_text(value)) return refuse({"config.type"});
    if (value.size() > 18) return refuse({"config.type"});  // beyond any integer field
    x = std::strtod(value.c_str(), nullptr);
    if (x < 0 && r.lo >= 0) return refuse({"config.type", "config.range"});  // unsigned fields refuse the sign
    if (x < 0 && !std::isfinite(r.lo)) return {Expect::Either, {}};  // an unsigned field without a range refuses it
    return x >= r.lo && x <= r.hi ? accept() : refuse({"config.range"});
  }
  if (value == ".nan") return refuse({"config.range"});
  if (value == ".inf") x = std::numeric_limits<double>::infinity();
  else if (value == "-.inf") x = -std::numeric_limits<double>::infinity();
  else if (!number(value, x)) return refuse({"config.type"});
  return x >= r.lo && x <= r.hi ? accept() : refuse({"config.range"});
}

const std::vector<std::pair<const char*, std::function<std::string(const std::string&)>>>& config_values() {
  static const std::vector<std::pair<const char*, std::function<std::string(const std::string&)>>> v = {
      {"a list", [](const std::string&) { return "[1, 2]"; }},
      {".nan", [](const std::string&) { return ".nan"; }},
      {".inf", [](const std::string&) { return ".inf"; }},
      {"negative", [](const std::string& o) { return o.size() && o[0] == '-' ? o.substr(1) : (o == "0" ? "-1" : "-" + o); }},
      {"zero", [](const std::string&) { return "0"; }},
      {"huge", [](const std::string& o) { return integer_text(o) ? "99999999999999999999" : "1e300"; }},
      {"a word", [](const std::string&) { return "abc"; }},
      {"a fraction", [](const std::string&) { return "0.5"; }},
      {"-huge", [](const std::string&) { return "-1e300"; }},
  };
  return v;
}

std::string with_line(const std::vector<std::string>& lines, std::size_t i, const std::string& text) {
  std::string out;
  for (std::size_t k = 0; k < lines.size(); ++k) out += (k == i ? text : lines[k]) + "\n";
  return out;
}

std::vector<Mutation> config_mutations(const std::string& printed) {
  std::vector<Mutation> m;
  std::vector<std::string> lines;
  {
    std::istringstream in(printed);
    std::string l;
    while (std::getline(in, l)) lines.push_back(l);
  }
  auto add = [&](const std::string& name, Expectation e, const std::string& text, bool sampled) {
    m.push_back({"config", name, "cfg.yaml", std::move(e), [text](const fs::path& r) { put(r / "cfg.yaml", text); }, sampled});
  };
  const auto leaves = config_leaves(lines);
  const auto& values = config_values();
  for (std::size_t i = 0; i < leaves.size(); ++i) {
    const Leaf& leaf = leaves[i];
    if (leaf.value.empty()) continue;  // a section
    for (std::size_t k = 0; k < values.size(); ++k) {
      // Outside the long mode two values a leaf, rotating so that every value meets every kind of field.
      if (!long_mode() && k != i % values.size() && k != (i + 4) % values.size()) continue;
      const std::string v = values[k].second(leaf.value);
      add(leaf.key + " = " + values[k].first + " (" + v + ")", config_oracle(leaf, v),
          with_line(lines, leaf.line, leaf.indent + leaf.key + ": " + v), false);
    }
  }
  // Related fields, found by their names (min_X / max_X, X_min_Y / X_max_Y in one section): the lower
  // one set above the upper one, within its own range, is refused as a relation.
  auto section_of = [&](std::size_t i) {  // the nearest section line above a leaf with less indent
    for (std::size_t k = i; k-- > 0;)
      if (leaves[k].value.empty() && leaves[k].indent.size() < leaves[i].indent.size()) return k;
    return leaves.size();
  };
  for (std::size_t i = 0; i < leaves.size(); ++i) {
    const Leaf& lo = leaves[i];
    std::string upper = lo.key;
    const auto at = upper.rfind("min_") == 0 ? 0 : upper.find("_min_");
    if (lo.value.empty() || at == std::string::npos) continue;
    upper.replace(upper.find("min", at), 3, "max");
    for (std::size_t j = 0; j < leaves.size(); ++j) {
      const Leaf& hi = leaves[j];
      if (hi.key != upper || hi.indent != lo.indent || section_of(i) != section_of(j)) continue;
      double h;
      if (!number(hi.value, h)) continue;
      const bool is_int = integer_text(lo.value);
      const double above = is_int ? std::floor(h) + 1 : h * 1.5 + 0.5;
      const Range r = range_of(lo.doc);
      if (!(above >= r.lo && above <= r.hi)) continue;  // the lower field cannot exceed it
      std::ostringstream v;
      if (is_int) v << static_cast<long long>(above);
      else v << above;
      add(lo.key + " above " + hi.key + " (" + v.str() + ")", refuse({"config.relations"}),
          with_line(lines, lo.line, lo.indent + lo.key + ": " + v.str()), false);
    }
  }
  // Values inside a range that would quietly disable what the field tunes.
  for (const Leaf& leaf : leaves)
    if (leaf.key == "resolution_m")
      add(leaf.key + " = 0", refuse({"config.range"}), with_line(lines, leaf.line, leaf.indent + leaf.key + ": 0"), false);

  // Keys and the file itself.
  if (!leaves.empty()) {
    const Leaf& a = leaves.front();
    add("a misspelt key", refuse({"config.known_key"}), with_line(lines, a.line, a.indent + a.key + "x: " + a.value), false);
    const std::string line = lines[a.line];
    add("a key twice", refuse({"config.unique_key"}), with_line(lines, a.line, line + "\n" + line), false);
    add("a key with a control byte", refuse({"config.known_key"}), printed + "\x1b[2Jke\x07y: 1\n", false);
    add("an unclosed list", refuse({"config.yaml"}), with_line(lines, a.line, a.indent + a.key + ": [1, 2"), false);
  }
  add("a list at the top", refuse({"config.yaml"}), "- 1\n- 2\n", false);
  add("a tab indentation", refuse({"config.yaml", "config.known_key", "config.type"}), "a:\n\tb: 1\n", false);
  add("an empty file", accept(), "", false);
  add("random bytes", {Expect::Either, {}}, random_bytes(300, 7), false);
  m.push_back({"config", "a folder in its place", "cfg.yaml", refuse({"config.yaml"}),
               [](const fs::path& r) {
                 fs::remove_all(r / "cfg.yaml");
                 fs::create_directories(r / "cfg.yaml");
               }});
  m.push_back({"config", "missing", "cfg.yaml", refuse({"config.yaml"}), [](const fs::path& r) { fs::remove(r / "cfg.yaml"); }});
  return m;
}

struct ConfigProgram {
  std::string name, command;  // command before " --config FILE --print-config"
};
std::vector<ConfigProgram> config_programs() {
  std::vector<ConfigProgram> p = {
      {"segmap-kitti-info", app("segmap-kitti-info")},
      {"segmap-segment", app("segmap-segment")},
      {"segmap-dataset extract", app("segmap-dataset") + "extract"},
      {"segmap-localize", app("segmap-localize")},
      {"segmap-odometry", app("segmap-odometry")},
      {"segmap-eval", app("segmap-eval")},
      {"segmap-simulate", app("segmap-simulate")},
  };
#ifdef SEGMAP_HAVE_TRAIN
  p.push_back({"segmap-train", app("segmap-train")});
#endif
  return p;
}

}  // namespace

TEST_CASE("bad-input matrix: every field of every program's config, and the config file itself",
          "[bad_input][matrix][app][e2e]") {
  test::TempDir t("segmap-matrix-config");
  std::vector<Result> all;
  std::size_t n_mutations = 0, n_programs = 0;
  for (const ConfigProgram& cp : config_programs()) {
    const auto printed = test::run_command(cp.command + " --print-config");
    INFO(cp.command << "\n" << printed.output);
    REQUIRE(printed.exit_code == 0);
    const fs::path valid = t / ("valid-" + std::to_string(n_programs++));
    test::write_text(valid / "cfg.yaml", printed.output);
    const auto mutations = config_mutations(printed.output);
    n_mutations += mutations.size();
    const std::string base = cp.command;
    const std::vector<Program> programs = {
        {cp.name, [base](const fs::path& in, const fs::path&) { return base + " --config " + (in / "cfg.yaml").string() + " --print-config"; }}};
    // The printed config reads back.
    REQUIRE(test::run_command(programs[0].command(valid, t / "o")).exit_code == 0);
    auto results = run_cases(cross(mutations, programs, valid), t / "work");
    all.insert(all.end(), results.begin(), results.end());
  }
  report(all, "YAML configs (" + std::to_string(n_mutations) + " mutations of " + std::to_string(n_programs) +
                  " programs' configs)");
  check_results(all);
}

namespace {

// ---------------------------------------------------------------------------------------------
// The other inputs: scan folders and trajectories, bags, datasets, map files, models, command lines.

std::vector<Mutation> folder_mutations(const fs::path& dir) {
  std::vector<Mutation> m;
  const std::string scan = "scans/000002.bin";
  const std::string bytes = io::read_file(dir / scan);
  file_mutations(m, "folder scan", dir, scan,
                 [](const std::string& b) {
                   Expectation e = oracle_scan(b, 0);
                   if (!e.invariants.empty() && e.invariants[0] == "scan.size") return refuse({"folder.bin_size"});
                   return e;
                 },
                 {{"the trajectory", io::read_file(dir / "trajectory.txt")}});
  m.push_back({"folder scan", "a folder named like a scan", "000009.bin", refuse({"folder.regular"}),
               [](const fs::path& r) { fs::create_directories(r / "scans/000009.bin"); }});
  m.push_back({"folder scan", "a scan more than the trajectory", "trajectory.txt", refuse({"folder.count"}),
               [scan](const fs::path& r) { fs::copy_file(r / scan, r / "scans/000099.bin"); }});
  auto traj = [](const std::string& t) { return oracle_poses(t, kFrames, "trajectory"); };
  field_mutations(m, "trajectory", dir, "trajectory.txt", {2}, 0, traj);
  file_mutations(m, "trajectory", dir, "trajectory.txt", traj, {{"times.txt", io::read_file(dir / "times.txt")}});
  auto times = [](const std::string& t) { return oracle_times(t, kFrames, true); };
  field_mutations(m, "folder times", dir, "times.txt", {3}, 0, times);
  file_mutations(m, "folder times", dir, "times.txt", times, {});
  return m;
}

// Mutations of a file that only its own reader can judge: every change is refused (a checksum, a
// magic, a format that does not survive a cut), naming the file, for one of `ids`.
std::vector<Mutation> opaque_mutations(const std::string& kind, const fs::path& dir, const std::string& rel,
                                       const std::vector<std::string>& ids,
                                       const std::vector<std::pair<std::string, std::string>>& foreign) {
  std::vector<Mutation> m;
  std::vector<std::string> all = ids;
  for (const char* f : {"file.regular", "file.exists", "file.readable"}) all.push_back(f);
  file_mutations(m, kind, dir, rel, [all](const std::string&) { return refuse(all); }, foreign);
  const std::string good = io::read_file(dir / rel);
  for (std::size_t at : {std::size_t{9}, good.size() / 2, good.size() - 9}) {
    std::string b = good;
    b[at] = static_cast<char>(b[at] ^ 0x10);
    m.push_back({kind, rel + " one bit flipped at byte " + std::to_string(at), fs::path(rel).filename().string(), refuse(all),
                 [rel, b](const fs::path& r) { put(r / rel, b); }});
  }
  m.push_back({kind, rel + " one byte appended", fs::path(rel).filename().string(), refuse(all),
               [rel, good](const fs::path& r) { put(r / rel, good + "x"); }});
  m.push_back({kind, rel + " missing", fs::path(rel).filename().string(), refuse(all), [rel](const fs::path& r) { fs::remove(r / rel); }});
  return m;
}

}  // namespace

TEST_CASE("bad-input matrix: scan folders, trajectories, bags, datasets, map files, models and command lines",
          "[bad_input][matrix][app][e2e]") {
  test::TempDir t("segmap-matrix-other");
  const fs::path drive = t / "drive";
  make_drive(drive);
  const auto kitti = [drive](const fs::path&) { return "--kitti " + drive.string(); };
  std::vector<Result> all;
  auto run = [&](const std::vector<Mutation>& mutations, const std::vector<Program>& programs, const fs::path& valid) {
    auto results = run_matrix(mutations, programs, valid, t / "work");
    all.insert(all.end(), results.begin(), results.end());
  };

  // A folder of the drive's scans with its trajectory (KITTI format, the velodyne poses) and times.
  const fs::path folder = t / "folder";
  {
    const auto seq = io::KittiSequence::open(drive, "00");
    PoseList poses;
    std::string times;
    for (std::size_t f : seq.frames()) {
      fs::create_directories(folder / "scans");
      fs::copy_file(seq.scan_path(f), folder / "scans" / (io::frame_name(f) + ".bin"));
      poses.push_back(seq.pose_velo(f));
      char buf[40];
      std::snprintf(buf, sizeof buf, "%.9g\n", seq.time(f));
      times += buf;
    }
    io::write_poses_file(folder / "trajectory.txt", poses);
    test::write_text(folder / "times.txt", times);
  }
  run(folder_mutations(folder), drive_programs([](const fs::path& in) {
        return "--scans " + (in / "scans").string() + " --trajectory " + (in / "trajectory.txt").string() + " --times " +
               (in / "times.txt").string();
      }),
      folder);

  // The same scans as PCD files (segmap-convert's layout: OUT/NNNNNN.pcd, trajectory.txt, times.txt).
  {
    const fs::path pcd = t / "pcd";
    const auto made = test::run_command(app("segmap-convert") + "--kitti " + drive.string() + " --to pcd --out " +
                                        (pcd / "scans").string());
    INFO(made.output);
    REQUIRE(made.exit_code == 0);
    std::vector<Mutation> m;
    const std::string rel = "scans/000002.pcd";
    const std::string good = io::read_file(pcd / rel);
    const std::vector<std::string> cloud_ids = {"cloud.readable", "cloud.layout", "cloud.xyz", "file.regular"};
    // segmap-convert writes binary PCD (x y z intensity, float32) as PCL does, the data padded to a page:
    // a cut that keeps every point is still a valid file.
    const auto data_at = good.find("DATA binary\n");
    const auto width_at = good.find("\nWIDTH ");
    REQUIRE(data_at != std::string::npos);
    REQUIRE(width_at != std::string::npos);
    const std::size_t needed = data_at + 12 + 16 * std::stoull(good.substr(width_at + 7));
    file_mutations(m, "point cloud", pcd, rel,
                   [cloud_ids, good, needed](const std::string& b) {
                     if (b.empty()) return Expectation{Expect::Either, {}};
                     if (b.size() >= needed && good.compare(0, b.size(), b) == 0) return accept();
                     return refuse(cloud_ids);
                   },
                   {{"a PLY header", "ply\nformat ascii 1.0\nend_header\n"}});
    struct Header {
      const char* what;
      std::string from, to;
      std::vector<std::string> ids;
    };
    const std::vector<Header> headers = {
        {"FIELDS without x", "FIELDS x ", "FIELDS a ", {"cloud.xyz"}},
        {"an unknown TYPE", "TYPE F", "TYPE Q", {"cloud.readable", "cloud.layout"}},
        {"a SIZE of 3", "SIZE 4", "SIZE 3", {"cloud.readable", "cloud.layout"}},
        {"a WIDTH beyond the data", "WIDTH ", "WIDTH 9", {"cloud.readable", "cloud.layout"}},
        {"an unknown DATA kind", "DATA binary", "DATA zipped", {"cloud.readable", "cloud.layout"}},
    };
    for (const Header& h : headers) {
      const auto at = good.find(h.from);
      if (at == std::string::npos) continue;
      std::string b = good;
      b.replace(at, h.from.size(), h.to);
      m.push_back({"point cloud", rel + " " + h.what, "000002.pcd", refuse(h.ids), [rel, b](const fs::path& r) { put(r / rel, b); }});
    }
    // A TUM trajectory in place of the KITTI one: valid, and with two stamps swapped.
    {
      const auto seq = io::KittiSequence::open(drive, "00");
      std::string tum, swapped;
      std::vector<std::string> rows;
      for (std::size_t f : seq.frames()) {
        const Pose T = seq.pose_velo(f);
        const Eigen::Quaterniond q(T.rotation());
        char buf[256];
        std::snprintf(buf, sizeof buf, "%.9f %.9f %.9f %.9f %.12f %.12f %.12f %.12f", seq.time(f), T.translation().x(),
                      T.translation().y(), T.translation().z(), q.x(), q.y(), q.z(), q.w());
        rows.push_back(buf);
      }
      for (const auto& r : rows) tum += "# time x y z qx qy qz qw\n" + r + "\n";
      std::swap(rows[2], rows[3]);
      for (const auto& r : rows) swapped += r + "\n";
      m.push_back({"trajectory", "a TUM trajectory", "", accept(),
                   [tum](const fs::path& r) { put(r / "scans/trajectory.txt", tum); }});
      m.push_back({"trajectory", "a TUM trajectory with two stamps swapped", "trajectory.txt", refuse({"trajectory.times"}),
                   [swapped](const fs::path& r) { put(r / "scans/trajectory.txt", swapped); }});
    }
    run(m, drive_programs([](const fs::path& in) {
          return "--scans " + (in / "scans").string() + " --trajectory " + (in / "scans/trajectory.txt").string() + " --times " +
                 (in / "scans/times.txt").string();
        }),
        pcd);
  }

  // A dataset of the drive, a map file of it, and model files that are not models.
  const fs::path files = t / "files";
  fs::create_directories(files);
  {
    const auto r = test::run_command(app("segmap-dataset") + "extract --kitti " + drive.string() + " --config " + kDatasetConfig +
                                     " --out " + (files / "d.h5").string());
    INFO(r.output);
    REQUIRE(r.exit_code == 0);
    const auto m = test::run_command(app("segmap-localize") + "--kitti " + drive.string() + " --descriptor eigen --config " +
                                     kLocalizeConfig + " --mode online --no-plots --no-viewer --save-map " +
                                     (files / "m.map").string() + " --out " + (t / "map-run").string());
    INFO(m.output);
    REQUIRE(m.exit_code == 0);
  }
  fs::copy_file(files / "d.h5", files / "d2.h5");
  const std::string h5 = io::read_file(files / "d.h5"), map = io::read_file(files / "m.map");
  const std::vector<std::string> dataset_ids = {"dataset.signature", "dataset.checksum", "dataset.schema"};
  const std::vector<Program> dataset_programs = {
      {"segmap-dataset info", [](const fs::path& in, const fs::path&) { return app("segmap-dataset") + "info " + (in / "d.h5").string(); }},
      {"segmap-dataset merge",
       [](const fs::path& in, const fs::path& out) {
         return app("segmap-dataset") + "merge " + (in / "d.h5").string() + " " + (in / "d2.h5").string() + " --out " +
                (out / "m.h5").string();
       }},
  };
  run(opaque_mutations("dataset", files, "d.h5", dataset_ids, {{"the map file", map}, {"a text file", "a: 1\n"}}),
      dataset_programs, files);
  std::vector<Program> dataset_readers_no_valid = {
      {"segmap-eval", [](const fs::path& in, const fs::path& out) {
         return app("segmap-eval") + "--data " + (in / "d.h5").string() + " --baseline eigen --out " + (out / "ev").string();
       }}};
#ifdef SEGMAP_HAVE_TRAIN
  dataset_readers_no_valid.push_back({"segmap-train", [](const fs::path& in, const fs::path& out) {
                                        return app("segmap-train") + "--data " + (in / "d.h5").string() + " --out " +
                                               (out / "run").string() + " --epochs 1 --quiet --no-plot";
                                      }});
#endif
  {
    auto results = run_cases(cross(opaque_mutations("dataset", files, "d.h5", dataset_ids, {{"the map file", map}}),
                                   dataset_readers_no_valid, files),
                             t / "work");
    all.insert(all.end(), results.begin(), results.end());
  }
  const std::vector<std::string> map_ids = {"map.magic", "map.checksum", "map.values"};
  const std::vector<Program> map_programs = {
      {"segmap-map info", [](const fs::path& in, const fs::path&) { return app("segmap-map") + "info " + (in / "m.map").string(); }},
      {"segmap-localize --map",
       [kitti](const fs::path& in, const fs::path& out) {
         return app("segmap-localize") + kitti(in) + " --descriptor eigen --config " + kLocalizeConfig +
                " --mode map-query --map " + (in / "m.map").string() + " --no-plots --no-viewer --out " + (out / "loc").string();
       }},
  };
  run(opaque_mutations("map file", files, "m.map", map_ids, {{"the dataset", h5.substr(0, 5000)}}), map_programs, files);
  {
    test::write_text(files / "model.pt", "PK\x03\x04 not a TorchScript archive");
    std::vector<Mutation> models = {
        {"model", "a zip header and text", "model.pt", refuse({"model.torchscript"}), [](const fs::path&) {}},
        {"model", "empty", "model.pt", refuse({"model.torchscript"}), [](const fs::path& r) { put(r / "model.pt", ""); }},
        {"model", "random bytes", "model.pt", refuse({"model.torchscript"}),
         [](const fs::path& r) { put(r / "model.pt", random_bytes(4096, 3)); }},
        {"model", "the map file", "model.pt", refuse({"model.torchscript"}), [map](const fs::path& r) { put(r / "model.pt", map); }},
        {"model", "a folder", "model.pt", refuse({"model.torchscript", "file.regular"}),
         [](const fs::path& r) {
           fs::remove(r / "model.pt");
           fs::create_directories(r / "model.pt");
         }},
        {"model", "missing", "model.pt", refuse({"model.torchscript", "file.exists"}),
         [](const fs::path& r) { fs::remove(r / "model.pt"); }},
    };
    const std::vector<Program> model_programs = {
        {"segmap-localize --model",
         [kitti](const fs::path& in, const fs::path& out) {
           return app("segmap-localize") + kitti(in) + " --model " + (in / "model.pt").string() + " --no-plots --out " +
                  (out / "loc").string();
         }},
        {"segmap-eval --model", [](const fs::path& in, const fs::path& out) {
           return app("segmap-eval") + "--data " SEGMAP_DATASET_TINY " --model m=" + (in / "model.pt").string() +
                  " --out " + (out / "ev").string();
         }}};
    auto results = run_cases(cross(models, model_programs, files), t / "work");
    all.insert(all.end(), results.begin(), results.end());
  }

  // A bag of the drive.
  {
    const auto made = test::run_command(app("segmap-convert") + "--kitti " + drive.string() + " --to bag --out " +
                                        (t / "bag/drive.bag").string());
    if (made.exit_code != 0 && made.output.find("writes no bags") != std::string::npos) {
      WARN("this build has no ROS 1: the bag cases are skipped (scripts/test.sh builds with ROS)");
    } else {
      INFO(made.output);
      REQUIRE(made.exit_code == 0);
      // A bag has no checksum: a bit flipped inside a message's data is a valid bag with another value, and
      // bytes after its last record are not read.
      auto bag = opaque_mutations("bag", t / "bag", "drive.bag", {"bag.readable", "bag.messages", "bag.topic", "bag.poses"},
                                  {{"the map", map}});
      for (Mutation& x : bag)
        if (x.name.find("bit flipped") != std::string::npos || x.name.find("appended") != std::string::npos)
          x.expected = {Expect::Either, {}};
      run(bag,
          drive_programs([](const fs::path& in) {
            return "--bag " + (in / "drive.bag").string() + " --topic /points --odometry-topic /odom";
          }),
          t / "bag");
    }
  }

  // Command lines: an unknown option, an unknown subcommand, outputs that cannot be written.
  {
    std::vector<Mutation> cli = {
        {"command line", "an unknown option", "--no-such-option", refuse({"cli.known"}), [](const fs::path&) {}},
        {"command line", "an output under a regular file", "regular-file", refuse({"output.writable"}), [](const fs::path& r) {
           test::write_text(r / "regular-file", "x");
         }},
    };
    std::vector<Program> progs;
    for (const Program& p : drive_programs(kitti)) {
      progs.push_back({p.name + " " + "--no-such-option", [p](const fs::path& in, const fs::path& out) {
                         return p.command(in, out) + " --no-such-option";
                       }});
    }
    std::vector<Case> cases;
    for (const Program& p : progs) cases.push_back({&cli[0], &p, files});
    std::vector<Program> out_progs;
    for (const Program& p : drive_programs(kitti)) {
      if (p.name == "segmap-kitti-info") continue;  // writes nothing
      out_progs.push_back({p.name, [p](const fs::path& in, const fs::path&) { return p.command(in, in / "regular-file"); }});
    }
    for (const Program& p : out_progs) cases.push_back({&cli[1], &p, files});
    std::vector<Mutation> subs = {
        {"command line", "segmap-dataset extrct", "extrct", refuse({"cli.subcommand"}), [](const fs::path&) {}},
        {"command line", "segmap-map infoo", "infoo", refuse({"cli.subcommand"}), [](const fs::path&) {}},
        {"command line", "segmap-dataset without a subcommand", "subcommand", refuse({"cli.subcommand"}), [](const fs::path&) {}},
        {"command line", "segmap-dataset merge onto a folder", "existing folder", refuse({"output.not_folder"}),
         [](const fs::path&) {}},
        {"command line", "segmap-dataset merge of a file with itself", "d.h5", refuse({"dataset.merge_distinct"}),
         [](const fs::path&) {}},
    };
    const std::vector<Program> sub_progs = {
        {"segmap-dataset", [](const fs::path& in, const fs::path&) { return app("segmap-dataset") + "extrct --kitti " + in.string(); }},
        {"segmap-map", [](const fs::path& in, const fs::path&) { return app("segmap-map") + "infoo " + (in / "m.map").string(); }},
        {"segmap-dataset", [](const fs::path&, const fs::path&) { return app("segmap-dataset"); }},
        {"segmap-dataset merge", [](const fs::path& in, const fs::path&) {
           return app("segmap-dataset") + "merge " + (in / "d.h5").string() + " " + (in / "d2.h5").string() + " --out " +
                  in.string();
         }},
        {"segmap-dataset merge", [](const fs::path& in, const fs::path& out) {
           return app("segmap-dataset") + "merge " + (in / "d.h5").string() + " " + (in / "." / "d.h5").string() +
                  " --out " + (out / "m.h5").string();
         }},
    };
    for (std::size_t i = 0; i < subs.size(); ++i) cases.push_back({&subs[i], &sub_progs[i], files});
    // Scan sources: options of one with another, two at once, a folder that does not exist, a poses file
    // that does not exist.
    const std::vector<std::pair<Mutation, std::string>> sources = {
        {{"command line", "--topic with --kitti", "--topic", refuse({"cli.source"}), [](const fs::path&) {}},
         "--kitti " + drive.string() + " --topic /points"},
        {{"command line", "--kitti and --scans", "give one of", refuse({"cli.source"}), [](const fs::path&) {}},
         "--kitti " + drive.string() + " --scans " + drive.string()},
        {{"command line", "--scans of a missing folder", "nope", refuse({"folder.exists"}), [](const fs::path&) {}},
         "--scans " + (t / "nope").string()},
        {{"command line", "poses_file that does not exist", "nowhere.txt", refuse({"poses.file"}), [](const fs::path&) {}},
         "--kitti " + drive.string() + " --set poses_file=" + (t / "nowhere.txt").string()},
    };
    static std::deque<Program> source_progs;
    for (const auto& [mutation, args] : sources)
      for (const Program& p : drive_programs([args = args](const fs::path&) { return args; })) {
        if (mutation.name.find("poses_file") != std::string::npos && p.name != "segmap-kitti-info") continue;  // its config
        source_progs.push_back(p);
        cases.push_back({&mutation, &source_progs.back(), files});
      }
    auto results = run_cases(cases, t / "work");
    all.insert(all.end(), results.begin(), results.end());
  }
  report(all, "scan folders, bags, datasets, map files, models, command lines");
  check_results(all);
}

TEST_CASE("the policy table of docs/architecture.md is the invariant lists", "[bad_input][policy]") {
  const std::string doc = io::read_file(SEGMAP_SOURCE_DIR "/docs/architecture.md");
  const std::string begin = "<!-- policy-table: generated from the invariant lists (segmap/app/input_catalogue.hpp) -->\n";
  const std::string end = "<!-- policy-table end -->";
  const auto a = doc.find(begin), b = doc.find(end);
  REQUIRE(a != std::string::npos);
  REQUIRE(b != std::string::npos);
  const std::string table = doc.substr(a + begin.size(), b - a - begin.size());
  const std::string want = policy::policy_table_markdown();
  if (table != want) {
    const fs::path file = fs::temp_directory_path() / "segmap-policy-table.md";
    test::write_text(file, want);
    FAIL("docs/architecture.md's policy table differs from the invariant lists; the table they give is in " << file.string()
         << " (scripts/policy-table.sh writes it into the document)");
  }
  // Every id is unique, and every invariant names its cause.
  std::set<std::string> ids;
  for (const auto& k : policy::all_invariants())
    for (const policy::Invariant* i = k.begin; i != k.end; ++i) {
      CHECK(ids.insert(i->id).second);
      CHECK(std::string(i->cause).size() > 0);
    }
}

TEST_CASE("every invariant of the input policy is a case of the bad-input matrix or of a named test",
          "[bad_input][policy]") {
  // The matrix names the invariants it expects literally; these are exercised by the tests named instead
  // (a crafted file each: a valid dataset with a NaN centroid, a map of another descriptor, ...).
  const std::map<std::string, std::string> elsewhere = {
      {"dataset.finite", "tests/dataset/test_dataset_hdf5.cpp"},
      {"dataset.references", "tests/dataset/test_dataset_hdf5.cpp"},
      {"map.describer", "tests/localization/test_map_file.cpp, tests/localization/test_localize_app.cpp"},
      {"model.segmap", "tests/trainer/test_export.cpp"},
      {"model.finite", "tests/trainer/test_export.cpp"},
      {"cloud.finite", "tests/io/test_scan_sources.cpp"},
      {"bag.topic", "tests/bad_input/test_bad_input.cpp, tests/rosbag/test_rosbag_source.cpp"},
      {"bag.poses", "tests/rosbag/test_rosbag_source.cpp"},
      {"bag.messages", "tests/rosbag/test_rosbag_source.cpp"},
      {"file.readable", "tests/io/test_scan_sources.cpp (not as root: root reads every file)"},
  };
  const std::string source = io::read_file(SEGMAP_SOURCE_DIR "/tests/bad_input/test_bad_input_matrix.cpp");
  const std::string body = source.substr(0, source.find("TEST_CASE(\"every invariant of the input policy"));
  for (const auto& k : policy::all_invariants())
    for (const policy::Invariant* i = k.begin; i != k.end; ++i) {
      const bool in_matrix = body.find("\"" + std::string(i->id) + "\"") != std::string::npos;
      INFO(i->id << (in_matrix ? " is in the matrix" : " is not in the matrix"));
      CHECK((in_matrix || elsewhere.count(i->id) > 0));
    }
  for (const auto& [id, where] : elsewhere) {
    INFO(id << " (" << where << ")");
    CHECK_NOTHROW(policy::invariant(id));
  }
}
