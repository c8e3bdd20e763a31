#include "segmap/app/progress.hpp"

#include <algorithm>
#include <cstdio>

#include <unistd.h>

namespace segmap::app {

using Clock = std::chrono::steady_clock;

std::string format_duration(double s) {
  char buf[32];
  if (s < 60) std::snprintf(buf, sizeof buf, "%.1fs", s);
  else if (s < 3600) std::snprintf(buf, sizeof buf, "%dm%02ds", int(s) / 60, int(s) % 60);
  else std::snprintf(buf, sizeof buf, "%dh%02dm", int(s) / 3600, (int(s) % 3600) / 60);
  return buf;
}

Progress::Progress(std::string label, std::size_t total, std::string unit, bool enabled)
    : label_(std::move(label)), unit_(std::move(unit)), total_(total), enabled_(enabled),
      tty_(::isatty(STDERR_FILENO) != 0), start_(Clock::now()), last_draw_(start_) {}

Progress::~Progress() {
  if (!finished_ && enabled_ && tty_ && done_ > 0) std::fputc('\n', stderr);
}

double Progress::elapsed_s() const {
  return std::chrono::duration<double>(Clock::now() - start_).count();
}

void Progress::set(std::size_t done) {
  done_ = done;
  if (!enabled_) return;
  const auto now = Clock::now();
  const double since = std::chrono::duration<double>(now - last_draw_).count();
  const std::size_t decile = total_ ? done_ * 10 / total_ : 0;
  if ((tty_ && since >= 0.2) || (!tty_ && (since >= 10.0 || decile > last_decile_))) {
    last_decile_ = decile;
    last_draw_ = now;
    draw(false);
  }
}

void Progress::finish() {
  if (finished_) return;
  finished_ = true;
  if (enabled_) draw(true);
}

void Progress::draw(bool final) {
  const double t = elapsed_s();
  const double rate = t > 0 ? double(done_) / t : 0.0;
  char buf[256];
  if (final) {
    std::snprintf(buf, sizeof buf, "%s: %zu %s in %s (%.1f %s/s)", label_.c_str(), done_, unit_.c_str(),
                  format_duration(t).c_str(), rate, unit_.c_str());
  } else if (total_) {
    const double eta = rate > 0 ? double(total_ - std::min(done_, total_)) / rate : 0.0;
    std::snprintf(buf, sizeof buf, "%s: %zu/%zu %s (%3.0f%%), %.1f %s/s, ETA %s", label_.c_str(), done_,
                  total_, unit_.c_str(), 100.0 * double(done_) / double(total_), rate, unit_.c_str(),
                  format_duration(eta).c_str());
  } else {
    std::snprintf(buf, sizeof buf, "%s: %zu %s, %.1f %s/s", label_.c_str(), done_, unit_.c_str(), rate,
                  unit_.c_str());
  }
  if (tty_) std::fprintf(stderr, "\r\033[K%s%s", buf, final ? "\n" : "");
  else std::fprintf(stderr, "%s\n", buf);
  std::fflush(stderr);
}

}  // namespace segmap::app
