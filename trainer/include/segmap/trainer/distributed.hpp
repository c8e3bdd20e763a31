#pragma once
// Data-parallel training: which rank this process is (from flags, torchrun's or SLURM's environment),
// joining the other ranks (c10d TCPStore rendezvous + ProcessGroupGloo, in distributed.cpp), and checks
// that every rank reads the same data. No LibTorch in this header: the training loop reaches the
// process group through trainer/src/cluster.hpp.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "segmap/common/error.hpp"
#include "segmap/trainer/config.hpp"

namespace segmap::trainer {

/// Another rank failed, is gone, or did not join in time. The message names the rank and the cause.
class DistributedError : public Error {
 public:
  using Error::Error;
};

/// Where this process stands in a distributed run. world_size 1: a plain single-process run.
struct Launch {
  int rank = 0;                           ///< 0 .. world_size - 1; rank 0 writes every output
  int world_size = 1;                     ///< 1: no process group at all (the single-process code path)
  int local_rank = 0;                     ///< index among the ranks on this machine (informational)
  std::string master_addr = "127.0.0.1";  ///< host of rank 0, which serves the rendezvous store
  int master_port = 29500;                ///< torchrun's default
};

/// Flags of segmap-train that override the environment (empty: not given).
struct LaunchFlags {
  std::optional<int> rank, world_size;
  std::string master;  ///< HOST:PORT
};

/// Flags first, then torchrun's RANK, WORLD_SIZE, LOCAL_RANK, MASTER_ADDR, MASTER_PORT, then SLURM's
/// SLURM_PROCID, SLURM_NTASKS, SLURM_LOCALID (its master address from MASTER_ADDR or --master).
/// Throws ConfigError naming the variable or flag that is malformed or inconsistent.
Launch resolve_launch(
    const LaunchFlags& flags,
    const std::function<const char*(const char*)>& getenv = [](const char* k) { return std::getenv(k); });

/// The process group of a distributed run (defined in trainer/src/cluster.hpp).
class Cluster;

/// Rendezvous through a c10d::TCPStore at master_addr:master_port (served by rank 0) and a Gloo process
/// group. Throws DistributedError naming the ranks that did not join within cfg.timeout_s.
std::shared_ptr<Cluster> join_cluster(const Launch& launch, const DistributedConfig& cfg);

int cluster_rank(const Cluster& c);
int cluster_size(const Cluster& c);

/// 64-bit FNV-1a of the file's bytes (8-byte words, then the tail): equal files, equal hashes.
std::uint64_t file_content_hash(const std::filesystem::path& path);

/// Every rank hashes its copy of `path`; throws DistributedError on every rank, naming the ranks whose
/// file differs from rank 0's, when they are not identical. `what` names the file's role ("--data").
void check_same_file_on_all_ranks(Cluster& c, const std::filesystem::path& path, const std::string& what);

/// Tells the other ranks why this one is stopping (they print it instead of a bare "connection lost").
/// Never throws. Rank 0, which serves the store, waits briefly for the others to read it.
void report_failure(Cluster& c, const std::string& message) noexcept;

/// Samples/s of a distributed run need one more figure: seconds spent in all-reduces per step and bytes
/// all-reduced per step on this rank, since the last call (for --verbose and the benchmark).
struct CommStats {
  double allreduce_seconds_per_step = 0;
  double bytes_per_step = 0;
  std::size_t steps = 0;
};
CommStats take_comm_stats(Cluster& c);

}  // namespace segmap::trainer
