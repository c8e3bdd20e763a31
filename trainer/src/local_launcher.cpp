#include "segmap/trainer/local_launcher.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <thread>

#include "segmap/common/error.hpp"

namespace segmap::trainer {

namespace {

volatile std::sig_atomic_t g_signal = 0;
extern "C" void remember_signal(int s) {
  g_signal = s;
}

std::string describe_status(int rank, int status) {
  if (WIFSIGNALED(status)) {
    const int s = WTERMSIG(status);
    return "rank " + std::to_string(rank) + " was killed by signal " + std::to_string(s) + " (" +
           strsignal(s) + ")";
  }
  return "rank " + std::to_string(rank) + " exited with code " + std::to_string(WEXITSTATUS(status));
}

}  // namespace

int free_local_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) throw Error(std::string("cannot open a socket to find a free port: ") + std::strerror(errno));
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  socklen_t len = sizeof a;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) != 0) {
    ::close(fd);
    throw Error(std::string("cannot find a free port on 127.0.0.1: ") + std::strerror(errno));
  }
  ::close(fd);
  return ntohs(a.sin_port);
}

int run_local_ranks(const LocalLaunch& l, const std::function<void(const std::string&)>& say) {
  using Clock = std::chrono::steady_clock;
  if (l.nproc < 1) throw ConfigError("--nproc must be >= 1");
  const std::string port = std::to_string(free_local_port());
  std::vector<std::string> args = l.args;
  if (l.threads > 0) {
    args.push_back("--threads");
    args.push_back(std::to_string(l.threads));
  }
  struct sigaction sa {};
  sa.sa_handler = remember_signal;
  sigemptyset(&sa.sa_mask);
  struct sigaction old_int {
  }, old_term{};
  sigaction(SIGINT, &sa, &old_int);
  sigaction(SIGTERM, &sa, &old_term);

  std::vector<pid_t> pids(static_cast<std::size_t>(l.nproc), -1);
  std::vector<int> status(pids.size(), 0);
  std::vector<bool> done(pids.size(), false);
  for (int r = 0; r < l.nproc; ++r) {
    const pid_t pid = ::fork();
    if (pid < 0)
      throw Error(std::string("cannot start rank ") + std::to_string(r) + ": " + std::strerror(errno));
    if (pid == 0) {
      sigaction(SIGINT, &old_int, nullptr);
      sigaction(SIGTERM, &old_term, nullptr);
      ::setenv("RANK", std::to_string(r).c_str(), 1);
      ::setenv("LOCAL_RANK", std::to_string(r).c_str(), 1);
      ::setenv("WORLD_SIZE", std::to_string(l.nproc).c_str(), 1);
      ::setenv("MASTER_ADDR", "127.0.0.1", 1);
      ::setenv("MASTER_PORT", port.c_str(), 1);
      std::vector<char*> argv;
      argv.push_back(const_cast<char*>(l.executable.c_str()));
      for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      ::execv(l.executable.c_str(), argv.data());
      std::fprintf(stderr, "segmap-train: cannot run %s: %s\n", l.executable.c_str(), std::strerror(errno));
      ::_exit(127);
    }
    pids[static_cast<std::size_t>(r)] = pid;
  }

  int failures = 0, forwarded = 0, escalation = 0;
  Clock::time_point first_failure{};
  std::size_t running = pids.size();
  while (running > 0) {
    int st = 0;
    const pid_t pid = ::waitpid(-1, &st, WNOHANG);
    if (pid > 0) {
      for (std::size_t r = 0; r < pids.size(); ++r)
        if (pids[r] == pid && !done[r]) {
          done[r] = true;
          status[r] = st;
          --running;
          if (!(WIFEXITED(st) && WEXITSTATUS(st) == 0)) {
            if (failures++ == 0) first_failure = Clock::now();
            say(describe_status(static_cast<int>(r), st));
          }
        }
      continue;
    }
    const int sig = g_signal;
    if (sig != 0 && sig != forwarded) {
      for (std::size_t r = 0; r < pids.size(); ++r)
        if (!done[r]) ::kill(pids[r], sig);
      forwarded = sig;
    }
    if (failures > 0) {
      const double since = std::chrono::duration<double>(Clock::now() - first_failure).count();
      const int want = since > l.grace_s + 5 ? 2 : (since > l.grace_s ? 1 : 0);
      if (want > escalation) {
        escalation = want;
        for (std::size_t r = 0; r < pids.size(); ++r)
          if (!done[r]) {
            if (want == 1)
              say("rank " + std::to_string(r) + " is still running " +
                  std::to_string(static_cast<int>(since)) + " s after a failure: stopping it");
            ::kill(pids[r], want == 1 ? SIGTERM : SIGKILL);
          }
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  sigaction(SIGINT, &old_int, nullptr);
  sigaction(SIGTERM, &old_term, nullptr);
  return failures > 0 || g_signal != 0 ? 1 : 0;
}

}  // namespace segmap::trainer
