// Which rank this process is in a distributed run: flags, then torchrun's environment, then SLURM's
// (no LibTorch here; joining the others is distributed.cpp's).

#include <optional>
#include <string>

#include "segmap/trainer/distributed.hpp"

namespace segmap::trainer {

namespace {

int parse_int(const std::string& text, const std::string& what) {
  std::size_t used = 0;
  int v = 0;
  try {
    v = std::stoi(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size()) throw ConfigError(what + " is '" + text + "', not an integer");
  return v;
}

}  // namespace

Launch resolve_launch(const LaunchFlags& flags, const std::function<const char*(const char*)>& getenv) {
  auto env = [&](const char* k) -> std::optional<std::string> {
    const char* v = getenv(k);
    if (!v || !*v) return std::nullopt;
    return std::string(v);
  };
  Launch l;
  std::string source;  // for messages
  if (auto r = env("RANK"), w = env("WORLD_SIZE"); r || w) {
    if (!r || !w) throw ConfigError("RANK and WORLD_SIZE must be set together (torchrun's convention)");
    l.rank = parse_int(*r, "RANK");
    l.world_size = parse_int(*w, "WORLD_SIZE");
    if (auto lr = env("LOCAL_RANK")) l.local_rank = parse_int(*lr, "LOCAL_RANK");
    source = "RANK/WORLD_SIZE";
  } else if (auto sr = env("SLURM_PROCID"), sn = env("SLURM_NTASKS"); sr && sn) {
    l.rank = parse_int(*sr, "SLURM_PROCID");
    l.world_size = parse_int(*sn, "SLURM_NTASKS");
    if (auto lr = env("SLURM_LOCALID")) l.local_rank = parse_int(*lr, "SLURM_LOCALID");
    source = "SLURM_PROCID/SLURM_NTASKS";
  }
  if (flags.rank) {
    l.rank = *flags.rank;
    source = "--rank/--world-size";
  }
  if (flags.world_size) l.world_size = *flags.world_size;
  if (flags.rank.has_value() != flags.world_size.has_value())
    throw ConfigError("--rank and --world-size must be given together");
  if (l.world_size < 1)
    throw ConfigError(source + ": the world size is " + std::to_string(l.world_size) + ", not >= 1");
  if (l.rank < 0 || l.rank >= l.world_size)
    throw ConfigError(source + ": rank " + std::to_string(l.rank) + " is outside 0.." +
                      std::to_string(l.world_size - 1));
  if (auto a = env("MASTER_ADDR")) l.master_addr = *a;
  if (auto p = env("MASTER_PORT")) l.master_port = parse_int(*p, "MASTER_PORT");
  if (!flags.master.empty()) {
    const auto colon = flags.master.rfind(':');
    if (colon == std::string::npos || colon == 0)
      throw ConfigError("--master is '" + flags.master + "', not HOST:PORT");
    l.master_addr = flags.master.substr(0, colon);
    l.master_port = parse_int(flags.master.substr(colon + 1), "the port of --master");
  }
  if (l.master_port < 1 || l.master_port > 65535)
    throw ConfigError("the master port " + std::to_string(l.master_port) + " is outside 1..65535");
  if (l.world_size > 1 && source == "SLURM_PROCID/SLURM_NTASKS" && flags.master.empty() &&
      !env("MASTER_ADDR"))
    throw ConfigError(
        "SLURM gives no master address: set MASTER_ADDR (e.g. the first host of "
        "$(scontrol show hostnames $SLURM_JOB_NODELIST)) or --master HOST:PORT");
  return l;
}

}  // namespace segmap::trainer
