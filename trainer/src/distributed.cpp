// Data-parallel training on PyTorch's c10d: a TCPStore served by rank 0 for the rendezvous, a Gloo
// process group for the collectives. Failures of other ranks become one DistributedError naming the
// rank: every rank publishes its own error in the store before it stops, and a heartbeat counter per
// rank tells a killed or frozen rank from a live one.

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>

#include <ATen/ATen.h>
#include <torch/csrc/distributed/c10d/PrefixStore.hpp>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include "cluster.hpp"

namespace segmap::trainer {

namespace {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

std::string first_line(const std::string& s) {
  const auto p = s.find('\n');
  return p == std::string::npos ? s : s.substr(0, p);
}

std::vector<std::uint8_t> bytes_of(const std::string& s) {
  return {s.begin(), s.end()};
}
std::string string_of(const std::vector<std::uint8_t>& v) {
  return {v.begin(), v.end()};
}

std::string key(const char* what, int rank) {
  return std::string(what) + "/" + std::to_string(rank);
}

std::string rank_list(const std::vector<int>& ranks) {
  std::string s = ranks.size() == 1 ? "rank " : "ranks ";
  for (std::size_t i = 0; i < ranks.size(); ++i) s += (i ? ", " : "") + std::to_string(ranks[i]);
  return s;
}

bool is_loopback(const std::string& host) {
  return host == "localhost" || host.rfind("127.", 0) == 0 || host == "::1";
}

constexpr milliseconds kHeartbeat{500};

}  // namespace

// The heartbeat thread's state, shared with the thread: when rank 0 is frozen its store never answers and
// the thread stays blocked in a read, so it is detached instead of joined and must not outlive its state.
struct Heartbeat {
  c10::intrusive_ptr<c10d::TCPStore> store;  // the thread's own client
  std::mutex mutex;
  std::condition_variable cv;
  bool stop = false, done = false;

  void run(int rank) {
    try {
      std::unique_lock<std::mutex> lock(mutex);
      while (!stop) {
        lock.unlock();
        store->add(key("hb", rank), 1);
        lock.lock();
        cv.wait_for(lock, kHeartbeat, [&] { return stop; });
      }
    } catch (...) {
      // The store is gone (rank 0 stopped): the main thread finds out at its next collective.
    }
    std::lock_guard<std::mutex> lock(mutex);
    done = true;
    cv.notify_all();
  }
};

struct Cluster::Impl {
  Launch launch;
  milliseconds timeout{};
  c10::intrusive_ptr<c10d::TCPStore> store;  // the main thread's client (rank 0: also the server)
  c10::intrusive_ptr<c10d::ProcessGroupGloo> pg;
  std::size_t bucket_bytes = 0;
  std::vector<at::Tensor> bucket_buffers;
  std::shared_ptr<Heartbeat> hb = std::make_shared<Heartbeat>();
  // Overlapped gradient buckets (watch_gradients): slot[i] = (bucket, offset) of parameter i.
  struct Slot {
    std::size_t bucket = 0;
    std::int64_t offset = 0, numel = 0;
  };
  std::vector<Slot> slots;
  std::vector<std::size_t> bucket_members, bucket_ready;
  std::vector<std::vector<bool>> bucket_seen;  // per bucket: which of its parameters arrived (by param index)
  std::vector<at::Tensor> overlap_flat;
  std::vector<std::vector<at::Tensor>> overlap_vec;  // the all-reduces' argument, alive until they finish
  std::vector<c10::intrusive_ptr<c10d::Work>> overlap_work;
  std::vector<bool> seen;
  bool armed = false;
  double weight = 1;
  std::exception_ptr hook_error;
  std::thread heartbeat;
  bool published = false;

  std::string where() const { return launch.master_addr + ":" + std::to_string(launch.master_port); }

  void stop_heartbeat() {
    if (!heartbeat.joinable()) return;
    std::unique_lock<std::mutex> lock(hb->mutex);
    hb->stop = true;
    hb->cv.notify_all();
    const bool done = hb->cv.wait_for(lock, milliseconds(1000), [&] { return hb->done; });
    lock.unlock();
    if (done)
      heartbeat.join();
    else
      heartbeat.detach();  // blocked on a frozen store; it holds its own state
  }

  // Why a collective failed, from the store: a rank's own error message, else the ranks whose heartbeat
  // stopped, else rank 0 when its store no longer answers.
  std::string diagnose(int self, int size) {
    try {
      store->setTimeout(milliseconds(2000));  // a frozen rank 0 never answers
      for (int k = 0; k < size; ++k) {
        if (k == self || !store->check({key("error", k)})) continue;
        const std::string msg = string_of(store->get(key("error", k)));
        store->add(key("ack", k), 1);
        return "rank " + std::to_string(k) + " failed: " + msg;
      }
      std::vector<std::int64_t> before(static_cast<std::size_t>(size));
      for (int k = 0; k < size; ++k) before[static_cast<std::size_t>(k)] = store->add(key("hb", k), 0);
      std::this_thread::sleep_for(kHeartbeat * 5);
      std::vector<int> stale;
      for (int k = 0; k < size; ++k) {
        if (k == self) continue;
        if (store->add(key("hb", k), 0) == before[static_cast<std::size_t>(k)] &&
            !store->check({key("peer", k)}))
          stale.push_back(k);
      }
      for (int k = 0; k < size; ++k)  // an error published while we watched
        if (k != self && store->check({key("error", k)})) {
          store->add(key("ack", k), 1);
          return "rank " + std::to_string(k) + " failed: " + string_of(store->get(key("error", k)));
        }
      if (!stale.empty())
        return rank_list(stale) +
               " stopped responding (killed, crashed, frozen, or its machine is unreachable)";
      return "a collective failed or did not finish within distributed.timeout_s (" +
             std::to_string(timeout.count() / 1000) +
             " s) while every rank still answers: a rank is slower than that allows (raise "
             "distributed.timeout_s) or "
             "the network between them drops the connection";
    } catch (const std::exception&) {
      if (self != 0)
        return "rank 0 is gone (it served the rendezvous store at " + where() + ", which no longer answers)";
      return "the rendezvous store of this rank no longer answers";
    }
  }
};

Cluster::Cluster(const Launch& launch, const DistributedConfig& cfg)
    : rank_(launch.rank), size_(launch.world_size), impl_(std::make_unique<Impl>()) {
  auto& I = *impl_;
  I.launch = launch;
  I.timeout = milliseconds(static_cast<std::int64_t>(cfg.timeout_s * 1000.0));
  I.bucket_bytes = static_cast<std::size_t>(std::max(1.0, cfg.bucket_mb * 1e6));
  const std::string me = "rank " + std::to_string(rank_) + " of " + std::to_string(size_);
  c10d::TCPStoreOptions so;
  so.port = static_cast<std::uint16_t>(launch.master_port);
  so.isServer = rank_ == 0;
  so.waitWorkers = false;  // our own join below names the ranks that are missing
  so.timeout = I.timeout;
  try {
    I.store = c10::make_intrusive<c10d::TCPStore>(launch.master_addr, so);
    c10d::TCPStoreOptions ho = so;
    ho.isServer = false;
    I.hb->store = c10::make_intrusive<c10d::TCPStore>(launch.master_addr, ho);
  } catch (const std::exception& e) {
    throw DistributedError(me +
                           (rank_ == 0 ? " cannot serve the rendezvous store on "
                                       : " cannot reach rank 0's rendezvous store at ") +
                           I.where() + " within " + std::to_string(static_cast<int>(cfg.timeout_s)) +
                           " s: " + first_line(e.what()));
  }
  if (I.store->add(key("claim", rank_), 1) != 1)
    throw DistributedError(me + ": another process already joined as rank " + std::to_string(rank_) + " at " +
                           I.where() + " (two launches share one master port?)");
  if (rank_ == 0) I.store->set("world_size", bytes_of(std::to_string(size_)));
  I.store->set(key("joined", rank_), bytes_of("1"));
  // Everyone joins within the timeout, or the missing ranks are named.
  std::vector<std::string> keys;
  for (int k = 0; k < size_; ++k) keys.push_back(key("joined", k));
  keys.push_back("world_size");
  const auto deadline = Clock::now() + I.timeout;
  while (!I.store->check(keys)) {
    if (Clock::now() > deadline) {
      std::vector<int> missing;
      for (int k = 0; k < size_; ++k)
        if (!I.store->check({key("joined", k)})) missing.push_back(k);
      throw DistributedError(me + ": " + rank_list(missing) + " did not join within " +
                             std::to_string(static_cast<int>(cfg.timeout_s)) + " s (rendezvous at " +
                             I.where() + "; distributed.timeout_s sets the wait)");
    }
    std::this_thread::sleep_for(milliseconds(20));
  }
  const std::string world0 = string_of(I.store->get("world_size"));
  if (world0 != std::to_string(size_))
    throw DistributedError(me + ": rank 0 runs with world size " + world0 + ", this rank with " +
                           std::to_string(size_) + " (set the same WORLD_SIZE / --world-size everywhere)");
  I.heartbeat = std::thread([hb = I.hb, rank = rank_] { hb->run(rank); });

  auto opts = c10d::ProcessGroupGloo::Options::create(I.timeout);
  try {
    if (const char* ifname = std::getenv("GLOO_SOCKET_IFNAME"); ifname && *ifname)
      opts->devices.push_back(c10d::ProcessGroupGloo::createDeviceForInterface(ifname));
    else if (is_loopback(launch.master_addr))
      opts->devices.push_back(c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1"));
    else
      opts->devices.push_back(c10d::ProcessGroupGloo::createDefaultDevice());
    opts->threads = 2;
    I.pg = c10::make_intrusive<c10d::ProcessGroupGloo>(
        c10::make_intrusive<c10d::PrefixStore>("gloo", I.store), rank_, size_, opts);
  } catch (const std::exception& e) {
    I.stop_heartbeat();
    throw DistributedError(me + ": the Gloo process group did not connect: " + first_line(e.what()) +
                           " (GLOO_SOCKET_IFNAME picks the network interface)");
  }
}

Cluster::~Cluster() {
  impl_->stop_heartbeat();
  impl_->pg.reset();
}

namespace {

[[noreturn]] void fail(Cluster::Impl& I, int self, int size, const char* op, const std::exception& e) {
  std::string why = I.diagnose(self, size);
  try {
    I.store->set(key("peer", self), bytes_of(why));  // so that others do not blame this rank in turn
  } catch (...) {
  }
  throw DistributedError("rank " + std::to_string(self) + ": " + why + " [" + op + ": " +
                         first_line(e.what()) + "]");
}

}  // namespace

#define SEGMAP_COLLECTIVE(op, expr)    \
  try {                                \
    expr;                              \
  } catch (const std::exception& e) {  \
    fail(*impl_, rank_, size_, op, e); \
  }

void Cluster::broadcast(std::vector<at::Tensor>& tensors) {
  at::NoGradGuard no_grad;
  for (auto& t : tensors) {
    std::vector<at::Tensor> v{t.is_contiguous() ? t : t.contiguous()};
    SEGMAP_COLLECTIVE("broadcast", impl_->pg->broadcast(v)->wait(impl_->timeout));
    if (!t.is_contiguous()) t.copy_(v[0]);
  }
}

void Cluster::broadcast_bytes(std::string& bytes) {
  std::vector<at::Tensor> n{at::full({1}, static_cast<std::int64_t>(bytes.size()), at::kLong)};
  SEGMAP_COLLECTIVE("broadcast", impl_->pg->broadcast(n)->wait(impl_->timeout));
  const auto size = n[0].item<std::int64_t>();
  std::vector<at::Tensor> b{at::empty({size}, at::kByte)};
  if (rank_ == 0) std::copy(bytes.begin(), bytes.end(), b[0].data_ptr<std::uint8_t>());
  SEGMAP_COLLECTIVE("broadcast", impl_->pg->broadcast(b)->wait(impl_->timeout));
  const auto* p = b[0].data_ptr<std::uint8_t>();
  bytes.assign(p, p + size);
}

void Cluster::allreduce_sum(std::vector<double>& values) {
  std::vector<at::Tensor> t{at::tensor(values, at::kDouble)};
  SEGMAP_COLLECTIVE("all-reduce", impl_->pg->allreduce(t)->wait(impl_->timeout));
  const double* p = t[0].data_ptr<double>();
  values.assign(p, p + values.size());
}

std::vector<std::int64_t> Cluster::allgather(std::int64_t value) {
  std::vector<at::Tensor> in{at::full({1}, value, at::kLong)};
  std::vector<std::vector<at::Tensor>> out(1);
  for (int k = 0; k < size_; ++k) out[0].push_back(at::empty({1}, at::kLong));
  SEGMAP_COLLECTIVE("all-gather", impl_->pg->allgather(out, in)->wait(impl_->timeout));
  std::vector<std::int64_t> r;
  for (const auto& t : out[0]) r.push_back(t.item<std::int64_t>());
  return r;
}

void Cluster::barrier() {
  SEGMAP_COLLECTIVE("barrier", impl_->pg->barrier()->wait(impl_->timeout));
}

double Cluster::allreduce_in_buckets(const std::vector<at::Tensor>& tensors, double weight) {
  // Buckets of consecutive tensors of one dtype, about bucket_bytes each, all in flight at once.
  struct Bucket {
    std::size_t first, last;
    std::vector<at::Tensor> flat;
    c10::intrusive_ptr<c10d::Work> work;
  };
  std::vector<Bucket> buckets;
  std::size_t bytes = 0, total = 0;
  for (std::size_t i = 0; i < tensors.size(); ++i) {
    const std::size_t nb = static_cast<std::size_t>(tensors[i].numel()) * tensors[i].element_size();
    if (buckets.empty() || bytes + nb > impl_->bucket_bytes ||
        tensors[buckets.back().first].scalar_type() != tensors[i].scalar_type()) {
      buckets.push_back({i, i, {}, {}});
      bytes = 0;
    }
    buckets.back().last = i;
    bytes += nb;
    total += nb;
  }
  // The flat buffers are kept from step to step (a fresh 37 MB tensor per step costs page faults).
  auto& keep = impl_->bucket_buffers;
  keep.resize(std::max(keep.size(), buckets.size()));
  for (std::size_t k = 0; k < buckets.size(); ++k) {
    auto& b = buckets[k];
    std::int64_t n = 0;
    for (std::size_t i = b.first; i <= b.last; ++i) n += tensors[i].numel();
    if (!keep[k].defined() || keep[k].numel() != n || keep[k].scalar_type() != tensors[b.first].scalar_type())
      keep[k] = at::empty({n}, tensors[b.first].options());
    std::int64_t at = 0;
    for (std::size_t i = b.first; i <= b.last; ++i) {
      keep[k].narrow(0, at, tensors[i].numel()).copy_(tensors[i].reshape({-1}));
      at += tensors[i].numel();
    }
    keep[k].mul_(weight);
    b.flat = {keep[k]};
    SEGMAP_COLLECTIVE("gradient all-reduce", b.work = impl_->pg->allreduce(b.flat));
  }
  for (auto& b : buckets) {
    SEGMAP_COLLECTIVE("gradient all-reduce", b.work->wait(impl_->timeout));
    std::int64_t at = 0;
    for (std::size_t i = b.first; i <= b.last; ++i) {
      const auto n = tensors[i].numel();
      tensors[i].copy_(b.flat[0].narrow(0, at, n).view_as(tensors[i]));
      at += n;
    }
  }
  return static_cast<double>(total);
}

void Cluster::average_gradients(const std::vector<at::Tensor>& params, const std::vector<at::Tensor>& buffers,
                                double weight) {
  at::NoGradGuard no_grad;
  const auto t0 = Clock::now();
  std::vector<at::Tensor> tensors;
  for (const auto& p : params)
    if (p.grad().defined()) tensors.push_back(p.grad());
  for (const auto& b : buffers) tensors.push_back(b);
  allreduce_bytes_ += allreduce_in_buckets(tensors, weight);
  allreduce_s_ += std::chrono::duration<double>(Clock::now() - t0).count();
  ++steps_;
}

void Cluster::watch_gradients(const std::vector<at::Tensor>& params) {
  auto& I = *impl_;
  I.slots.assign(params.size(), {});
  I.seen.assign(params.size(), false);
  std::size_t bytes = 0;
  for (std::size_t r = params.size(); r-- > 0;) {  // reverse: the order backward produces the gradients
    const auto& p = params[r];
    const std::size_t nb = static_cast<std::size_t>(p.numel()) * p.element_size();
    if (I.bucket_members.empty() || bytes + nb > I.bucket_bytes ||
        I.overlap_flat.back().scalar_type() != p.scalar_type()) {
      I.bucket_members.push_back(0);
      I.overlap_flat.push_back(at::empty({0}, p.options().requires_grad(false)));
      bytes = 0;
    }
    const std::size_t k = I.bucket_members.size() - 1;
    I.slots[r] = {k, I.overlap_flat[k].numel(), p.numel()};
    I.overlap_flat[k] = at::empty({I.overlap_flat[k].numel() + p.numel()}, I.overlap_flat[k].options());
    ++I.bucket_members[k];
    bytes += nb;
  }
  I.bucket_ready.assign(I.bucket_members.size(), 0);
  I.overlap_work.assign(I.bucket_members.size(), {});
  I.overlap_vec.assign(I.bucket_members.size(), {});
  Impl* impl = impl_.get();
  for (std::size_t i = 0; i < params.size(); ++i) {
    params[i].register_hook([impl, i](const at::Tensor& grad) {
      auto& J = *impl;
      if (!J.armed || J.hook_error) return;
      try {
        at::NoGradGuard no_grad;
        if (J.seen[i])
          throw std::logic_error(
              "a gradient arrived twice in one backward pass (set distributed.overlap: false)");
        J.seen[i] = true;
        const auto& s = J.slots[i];
        J.overlap_flat[s.bucket].narrow(0, s.offset, s.numel).copy_(grad.reshape({-1}));
        if (++J.bucket_ready[s.bucket] == J.bucket_members[s.bucket]) {
          J.overlap_flat[s.bucket].mul_(J.weight);
          J.overlap_vec[s.bucket] = {J.overlap_flat[s.bucket]};
          J.overlap_work[s.bucket] = J.pg->allreduce(J.overlap_vec[s.bucket]);
        }
      } catch (...) {
        J.hook_error = std::current_exception();
      }
    });
  }
}

void Cluster::begin_step(double weight) {
  auto& I = *impl_;
  I.weight = weight;
  std::fill(I.seen.begin(), I.seen.end(), false);
  std::fill(I.bucket_ready.begin(), I.bucket_ready.end(), 0);
  for (auto& w : I.overlap_work) w.reset();
  I.hook_error = nullptr;
  I.armed = true;
}

void Cluster::end_step(const std::vector<at::Tensor>& params, const std::vector<at::Tensor>& buffers) {
  auto& I = *impl_;
  at::NoGradGuard no_grad;
  const auto t0 = Clock::now();
  I.armed = false;
  if (I.hook_error) {
    try {
      std::rethrow_exception(I.hook_error);
    } catch (const std::exception& e) {
      fail(I, rank_, size_, "gradient all-reduce", e);
    }
  }
  // Buckets whose gradients did not all arrive (parameters without a gradient this step): zeros for those.
  for (std::size_t k = 0; k < I.bucket_members.size(); ++k) {
    if (I.overlap_work[k]) continue;
    for (std::size_t i = 0; i < params.size(); ++i)
      if (I.slots[i].bucket == k && !I.seen[i])
        I.overlap_flat[k].narrow(0, I.slots[i].offset, I.slots[i].numel).zero_();
    I.overlap_flat[k].mul_(I.weight);
    I.overlap_vec[k] = {I.overlap_flat[k]};
    SEGMAP_COLLECTIVE("gradient all-reduce", I.overlap_work[k] = I.pg->allreduce(I.overlap_vec[k]));
  }
  allreduce_bytes_ += allreduce_in_buckets(buffers, I.weight);  // the batch-norm statistics
  for (auto& w : I.overlap_work) SEGMAP_COLLECTIVE("gradient all-reduce", w->wait(I.timeout));
  for (std::size_t i = 0; i < params.size(); ++i) {
    if (!params[i].grad().defined()) continue;
    const auto& s = I.slots[i];
    params[i].mutable_grad().copy_(I.overlap_flat[s.bucket].narrow(0, s.offset, s.numel).view_as(params[i]));
  }
  for (const auto& f : I.overlap_flat) allreduce_bytes_ += static_cast<double>(f.numel()) * f.element_size();
  allreduce_s_ += std::chrono::duration<double>(Clock::now() - t0).count();
  ++steps_;
}

#undef SEGMAP_COLLECTIVE

void Cluster::publish_error(const std::string& message) noexcept {
  auto& I = *impl_;
  if (I.published) return;
  I.published = true;
  try {
    I.store->set(key("error", rank_), bytes_of(message));
  } catch (...) {
    return;
  }
  I.stop_heartbeat();
  try {
    // Closing the Gloo connections makes the others' next collective fail at once; rank 0 keeps serving
    // the store until they have read why (or a few seconds have passed).
    I.pg.reset();
    if (rank_ == 0) {
      const auto deadline = Clock::now() + std::min(I.timeout, milliseconds(10000));
      while (Clock::now() < deadline && I.store->add(key("ack", 0), 0) < size_ - 1)
        std::this_thread::sleep_for(milliseconds(50));
    }
  } catch (...) {
  }
}

CommStats Cluster::take_stats() {
  CommStats s;
  s.steps = steps_;
  if (steps_ > 0) {
    s.allreduce_seconds_per_step = allreduce_s_ / static_cast<double>(steps_);
    s.bytes_per_step = allreduce_bytes_ / static_cast<double>(steps_);
  }
  allreduce_s_ = allreduce_bytes_ = 0;
  steps_ = 0;
  return s;
}

std::shared_ptr<Cluster> join_cluster(const Launch& launch, const DistributedConfig& cfg) {
  return std::make_shared<Cluster>(launch, cfg);
}

int cluster_rank(const Cluster& c) {
  return c.rank();
}
int cluster_size(const Cluster& c) {
  return c.size();
}

std::uint64_t file_content_hash(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": cannot open for hashing");
  std::uint64_t h = io::kFnv1a64Basis;
  std::vector<char> buf(1 << 20);
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    h = io::fnv1a64(buf.data(), static_cast<std::size_t>(in.gcount()), h);
  }
  return h;
}

void check_same_file_on_all_ranks(Cluster& c, const std::filesystem::path& path, const std::string& what) {
  const auto all = c.allgather(static_cast<std::int64_t>(file_content_hash(path)));
  std::vector<int> differ;
  for (int k = 1; k < c.size(); ++k)
    if (all[static_cast<std::size_t>(k)] != all[0]) differ.push_back(k);
  if (differ.empty()) return;
  char h0[32];
  std::snprintf(h0, sizeof h0, "%016llx", static_cast<unsigned long long>(all[0]));
  throw DistributedError("the " + what + " file of " + rank_list(differ) +
                         " differs from rank 0's (content hash " + h0 + " on rank 0; this rank reads " +
                         path.string() + "): every rank must train on an identical copy");
}

void report_failure(Cluster& c, const std::string& message) noexcept {
  c.publish_error(message);
}

CommStats take_comm_stats(Cluster& c) {
  return c.take_stats();
}

}  // namespace segmap::trainer
