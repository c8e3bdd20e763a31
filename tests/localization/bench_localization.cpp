// bench_localization: per-scan latency of the localization pipeline (segmentation,
// description, retrieval, verification) on full-resolution scans, and the retrieval and
// verification kernels alone at several map sizes. Prints thread-CPU time next to wall time
// (the machine is shared; CPU time is what one dedicated core would take).
//
//   bench_localization --kitti ../shared/kitti --sequence 00                # fixture scans, map = same scans
//   bench_localization --kitti /tmp/sim-loops --map-scans 3000 --count 300  # map from 3000 scans, 300 queries
//   bench_localization --kernels                                            # kNN + verification vs map size

#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <random>

#include <CLI/CLI.hpp>

#include "segmap/description/cnn_descriptor.hpp"
#include "segmap/io/kitti.hpp"
#include "segmap/localization/localizer.hpp"

using namespace segmap;

namespace {
double cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * double(ts.tv_sec) + 1e-6 * double(ts.tv_nsec);
}
double wall_ms() {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
double pct(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(p * double(v.size() - 1) + 0.5))];
}

void kernels() {
  std::mt19937 rng(1);
  std::normal_distribution<float> g;
  const int dim = 64, k = 64, local = 60;
  std::printf("| map segments | kNN of %d local segments (k = %d), ms CPU | per query, us |\n| --- | --- | --- |\n", local, k);
  for (int n : {1000, 10000, 100000}) {
    recognition::DescriptorMatrix map(dim, n), q(dim, local);
    for (int i = 0; i < n; ++i)
      for (int d = 0; d < dim; ++d) map(d, i) = g(rng);
    for (int i = 0; i < local; ++i) q.col(i) = map.col(i * 7 % n) + 0.1f * recognition::DescriptorMatrix::Random(dim, 1);
    const recognition::DescriptorIndex index(map);
    std::vector<double> t;
    for (int rep = 0; rep < 5; ++rep) {
      const double c0 = cpu_ms();
      const auto r = index.knn(q, k);
      t.push_back(cpu_ms() - c0);
      if (r.size() != static_cast<std::size_t>(local)) std::abort();
    }
    std::printf("| %d | %.2f | %.0f |\n", n, pct(t, 0.5), 1e3 * pct(t, 0.5) / local);
  }
  // Verification of local x k candidates on a plausible street: 60 local segments among 3000 map ones.
  std::uniform_real_distribution<double> u(-50, 50);
  recognition::Point3List map_c, local_c;
  for (int i = 0; i < 3000; ++i) map_c.emplace_back(u(rng) * 10, u(rng) * 10, u(rng) / 20);
  for (int i = 0; i < local; ++i) local_c.push_back(map_c[static_cast<std::size_t>(i)]);
  std::printf("\n| candidates | edges | clique | graph ms (wall) | clique ms (wall) |\n| --- | --- | --- | --- | --- |\n");
  for (int kk : {25, 64, 128}) {
    std::vector<recognition::Candidate> c;
    for (int l = 0; l < local; ++l) {
      c.push_back({static_cast<std::uint32_t>(l), static_cast<std::uint32_t>(l), 0.f});
      for (int j = 1; j < kk; ++j) c.push_back({static_cast<std::uint32_t>(l), static_cast<std::uint32_t>(rng() % 3000), 1.f});
    }
    const double c0 = cpu_ms();
    const auto v = recognition::verify_candidates(local_c, map_c, c, {});
    (void)c0;
    std::printf("| %zu | %zu | %zu | %.2f | %.2f |\n", v.candidates, v.edges, v.clique_size, v.graph_ms, v.clique_ms);
  }
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App cli{"Per-scan latency of segment-based localization", "bench_localization"};
  std::string root, sequence = "00", model;
  int map_scans = 0, count = 0, repeat = 1;
  bool only_kernels = false;
  cli.add_option("--kitti", root, "KITTI-format folder");
  cli.add_option("--sequence", sequence)->capture_default_str();
  cli.add_option("--map-scans", map_scans, "Scans that build the map (0: every scan, queried again)");
  cli.add_option("--count", count, "Query scans timed (0: all remaining)");
  cli.add_option("--repeat", repeat, "Runs over the queries")->capture_default_str();
  cli.add_option("--model", model, "TorchScript model (CNN descriptor); default: eigenvalue features");
  cli.add_flag("--kernels", only_kernels, "Only time kNN and verification against map size");
  CLI11_PARSE(cli, argc, argv);
  try {
    if (only_kernels || root.empty()) {
      kernels();
      if (root.empty()) return 0;
    }
    auto describer = model.empty() ? description::make_eigen_describer() : description::make_cnn_describer(model);
    const auto seq = io::KittiSequence::open(root, sequence);
    const auto& frames = seq.frames();
    const std::size_t nm = map_scans > 0 ? std::min<std::size_t>(frames.size(), std::size_t(map_scans)) : frames.size();
    std::vector<io::Scan> scans;
    localization::LocalizerConfig lc;
    segmentation::SegmentationPipelineConfig sc;
    recognition::SegmentMap map(describer->dim());
    {
      localization::Localizer mapper(lc, sc, *describer);
      for (std::size_t i = 0; i < nm; ++i) {
        const io::Scan s = seq.read_scan(frames[i], false);
        mapper.process(s.points, {}, seq.pose_velo(frames[i]), seq.time(frames[i]), frames[i]);
        for (auto& d : mapper.take_completed()) map.insert(std::move(d.segment), d.descriptor);
      }
      mapper.flush();
      for (auto& d : mapper.take_completed()) map.insert(std::move(d.segment), d.descriptor);
    }
    std::vector<std::size_t> qf;
    for (std::size_t i = map_scans > 0 ? nm : 0; i < frames.size(); ++i) qf.push_back(frames[i]);
    if (count > 0 && qf.size() > std::size_t(count)) qf.resize(std::size_t(count));
    for (std::size_t f : qf) scans.push_back(seq.read_scan(f, false));
    std::vector<double> cpu, wall, seg, desc, ret, ver;
    std::size_t localized = 0, points = 0;
    for (int rep = 0; rep < repeat; ++rep) {
      localization::Localizer query(lc, sc, *describer, 1);
      for (std::size_t i = 0; i < qf.size(); ++i) {
        const double c0 = cpu_ms(), w0 = wall_ms();
        query.process(scans[i].points, {}, seq.pose_velo(qf[i]), seq.time(qf[i]), qf[i]);
        const auto r = query.localize(map, 0.0, false);
        cpu.push_back(cpu_ms() - c0);
        wall.push_back(wall_ms() - w0);
        const auto& t = query.timings();
        seg.push_back(t.segmentation_ms), desc.push_back(t.description_ms), ret.push_back(t.retrieval_ms),
            ver.push_back(t.verification_ms);
        localized += r.accepted ? 1 : 0;
        points += scans[i].points.size();
      }
    }
    std::printf("\n%s: descriptor %s, map %zu segments from %zu scans, %zu query scans x %d runs, %.1f k points per scan\n",
                root.c_str(), describer->name().c_str(), map.size(), nm, qf.size(), repeat,
                1e-3 * double(points) / double(std::max<std::size_t>(1, cpu.size())));
    std::printf("per scan, ms: CPU median %.1f (p10 %.1f, p90 %.1f, max %.1f); wall median %.1f\n", pct(cpu, 0.5),
                pct(cpu, 0.1), pct(cpu, 0.9), pct(cpu, 1.0), pct(wall, 0.5));
    std::printf("wall medians, ms: segmentation %.1f, description %.1f, retrieval %.2f, verification %.2f\n",
                pct(seg, 0.5), pct(desc, 0.5), pct(ret, 0.5), pct(ver, 0.5));
    std::printf("rate at the median CPU time: %.1f Hz; localized %zu of %zu\n", 1000.0 / pct(cpu, 0.5), localized,
                cpu.size());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_localization: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
