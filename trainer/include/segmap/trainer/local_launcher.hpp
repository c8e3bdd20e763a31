#pragma once
// `segmap-train --nproc N`: starts N ranks of a distributed run on this machine, like torchrun's
// --nproc_per_node. POSIX only; no LibTorch.

#include <functional>
#include <string>
#include <vector>

namespace segmap::trainer {

struct LocalLaunch {
  int nproc = 2;                  ///< ranks to start
  std::string executable;         ///< the program each rank runs (segmap-train itself)
  std::vector<std::string> args;  ///< its arguments (without --nproc); --threads is added when `threads` > 0
  int threads = 0;                ///< LibTorch threads per rank (0: keep the ranks' own setting)
  double grace_s = 60;            ///< after a rank fails, how long the others may take to stop by themselves
};

/// Starts the ranks with RANK, WORLD_SIZE, LOCAL_RANK, MASTER_ADDR=127.0.0.1 and a free MASTER_PORT set,
/// forwards SIGINT and SIGTERM to them, and waits. When a rank fails, the others get `grace_s` to stop on
/// their own (they notice within distributed.timeout_s), then SIGTERM, then SIGKILL. Returns 0 when every
/// rank succeeded, else 1; `say` receives one line per failed rank ("rank 1 was killed by signal 9
/// (Killed)").
int run_local_ranks(const LocalLaunch& launch, const std::function<void(const std::string&)>& say);

/// A TCP port on 127.0.0.1 that was free a moment ago (bound to port 0 and closed).
int free_local_port();

}  // namespace segmap::trainer
