#pragma once
// SIGINT and SIGTERM for a node that must finish its work before it exits (ros::init with
// NoSigintHandler): the first sets shutdown_requested(), a second exits at once (code 130).

#include <atomic>
#include <csignal>

#include <unistd.h>

namespace segmap::ros_node {

inline std::atomic<int>& shutdown_signals() {
  static std::atomic<int> count{0};
  return count;
}

inline void install_shutdown_signals() {
  struct sigaction sa {};
  sa.sa_handler = [](int) {
    if (shutdown_signals().fetch_add(1) >= 1) _exit(130);  // a second signal while finishing: leave at once
  };
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

inline bool shutdown_requested() { return shutdown_signals().load() > 0; }

}  // namespace segmap::ros_node
