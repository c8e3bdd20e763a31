#pragma once
// Progress of long work on stderr: count, rate and ETA. Redraws in place on a
// terminal (at most 5 times a second); in a log (CI) prints a line every 10 % or 10 s.

#include <chrono>
#include <cstddef>
#include <string>

namespace segmap::app {

class Progress {
 public:
  /// `unit` names what is counted ("scans"); total 0 means unknown.
  Progress(std::string label, std::size_t total, std::string unit = "items", bool enabled = true);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void set(std::size_t done);
  void add(std::size_t n = 1) { set(done_ + n); }
  /// Final line with the total time and mean rate.
  void finish();
  double elapsed_s() const;

 private:
  void draw(bool final);
  std::string label_, unit_;
  std::size_t total_, done_ = 0, last_decile_ = 0;
  bool enabled_, tty_, finished_ = false;
  std::chrono::steady_clock::time_point start_, last_draw_;
};

/// "1m05s", "12.3s".
std::string format_duration(double seconds);

}  // namespace segmap::app
