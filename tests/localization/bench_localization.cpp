// bench_localization: per-scan latency of the localization pipeline (segmentation,
// description, retrieval, verification) on full-resolution scans, and the retrieval and
// verification kernels alone at several map sizes. Prints thread-CPU time next to wall time
// (the machine is shared; CPU time is what one dedicated core would take).
//
//   bench_localization --kitti ../shared/kitti --sequence 00                # fixture scans, map = same scans
//   bench_localization --kitti /tmp/sim-loops --map-scans 3000 --count 300  # map from 3000 scans, 300 queries
//   bench_localization --kernels                                            # kNN + verification vs map size
//   bench_localization --kernels --descriptors MAP --queries MAP2           # + float vs int8 kNN on saved maps' descriptors
//   OMP_NUM_THREADS=1 bench_localization --scale 10000,100000,1000000         # exact float / int8 / FAISS IVF vs map size
//   OMP_NUM_THREADS=1 bench_localization --scale 1000000 --segment-map        # + whole SegmentMaps (map.index.type exact,
//                                                                            #   faiss-ivf): latency, recall, memory

#include <malloc.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <memory>
#include <random>

#include <CLI/CLI.hpp>

#include "segmap/description/cnn_descriptor.hpp"
#include "segmap/io/kitti.hpp"
#include "segmap/localization/localizer.hpp"
#include "segmap/localization/map_file.hpp"
#include "segmap/recognition/approximate_index.hpp"
#include "segmap/recognition/int8_dots.hpp"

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

// Resident memory of this process [bytes], after returning freed heap memory to the system.
std::size_t resident_bytes() {
  malloc_trim(0);
  std::ifstream f("/proc/self/statm");
  std::size_t pages = 0, resident = 0;
  f >> pages >> resident;
  return resident * std::size_t(sysconf(_SC_PAGESIZE));
}

// Share of the float index's k neighbours that `got` also returns (recall@k against float).
double recall_against(const std::vector<std::vector<recognition::Neighbor>>& want,
                      const std::vector<std::vector<recognition::Neighbor>>& got) {
  std::size_t common = 0, total = 0;
  for (std::size_t j = 0; j < want.size(); ++j) {
    std::vector<std::uint32_t> w;
    for (const auto& nb : want[j]) w.push_back(nb.index);
    std::sort(w.begin(), w.end());
    for (const auto& nb : got[j]) common += std::binary_search(w.begin(), w.end(), nb.index) ? 1 : 0;
    total += want[j].size();
  }
  return total ? double(common) / double(total) : 0.0;
}

// Float against int8 retrieval over one map: median CPU ms of `reps` kNN calls of all queries at
// once (the localizer's call), per query; bytes a descriptor; recall@k of int8 against float.
void float_vs_int8(const std::string& label, const DescriptorMatrix& map,
                   const DescriptorMatrix& queries, std::size_t k, int reps) {
  recognition::DescriptorIndexConfig fc, ic, gc;
  fc.descriptor_storage = "float";
  ic.descriptor_storage = gc.descriptor_storage = "int8";
  ic.int8_fit_size = gc.int8_fit_size = 1;
  gc.int8_distances = "dequantised-gemm";
  const recognition::DescriptorIndex fi(map, fc), ii(map, ic), gi(map, gc);
  auto time = [&](const recognition::DescriptorIndex& index, std::vector<std::vector<recognition::Neighbor>>& out) {
    std::vector<double> t;
    for (int rep = 0; rep < reps; ++rep) {
      const double c0 = cpu_ms();
      out = index.knn(queries, k);
      t.push_back(cpu_ms() - c0);
    }
    return 1e3 * pct(t, 0.5) / double(queries.cols());
  };
  std::vector<std::vector<recognition::Neighbor>> rf, ri, rg;
  const double tf = time(fi, rf), ti = time(ii, ri), tg = time(gi, rg);
  std::printf("| %s | %lld | %.0f | %.0f | %.0f | %zu / %zu | %.4f | %.4f |\n", label.c_str(), (long long)map.cols(), tf,
              ti, tg, fi.bytes_per_descriptor(), ii.bytes_per_descriptor(), recall_against(rf, ri),
              recall_against(rf, rg));
}

void int8_header(int local, std::size_t k) {
  std::printf("\nint8 integer kernel on this CPU: %s\n", recognition::int8::kernel_name(recognition::int8::best_kernel()));
  std::printf("\n| descriptors | map segments | float kNN, us per query | int8 integer, us | int8 dequantised GEMM, us | "
              "bytes a descriptor (float / int8) | recall@%zu int8 integer vs float | recall@%zu dequantised GEMM |\n"
              "| --- | --- | --- | --- | --- | --- | --- | --- |\n", k, k);
  (void)local;
}

void kernels(const std::string& descriptors_file, const std::string& queries_file) {
  std::mt19937 rng(1);
  std::normal_distribution<float> g;
  const int dim = 64, k = 64, local = 60;
  std::printf("| map segments | kNN of %d local segments (k = %d), ms CPU | per query, us |\n| --- | --- | --- |\n", local, k);
  std::vector<std::pair<DescriptorMatrix, DescriptorMatrix>> synthetic;
  for (int n : {1000, 10000, 100000}) {
    DescriptorMatrix map(dim, n), q(dim, local);
    for (int i = 0; i < n; ++i)
      for (int d = 0; d < dim; ++d) map(d, i) = g(rng);
    for (int i = 0; i < local; ++i) q.col(i) = map.col(i * 7 % n) + 0.1f * DescriptorMatrix::Random(dim, 1);
    recognition::DescriptorIndexConfig fc;
    fc.descriptor_storage = "float";
    const recognition::DescriptorIndex index(map, fc);
    std::vector<double> t;
    for (int rep = 0; rep < 5; ++rep) {
      const double c0 = cpu_ms();
      const auto r = index.knn(q, k);
      t.push_back(cpu_ms() - c0);
      if (r.size() != static_cast<std::size_t>(local)) std::abort();
    }
    std::printf("| %d | %.2f | %.0f |\n", n, pct(t, 0.5), 1e3 * pct(t, 0.5) / local);
    synthetic.emplace_back(std::move(map), std::move(q));
  }
  // The same maps and queries, float against int8; median of 7 calls.
  int8_header(local, k);
  for (const auto& [map, q] : synthetic) float_vs_int8("N(0, 1), queries = entries + U(-0.1, 0.1)", map, q, k, 7);
  if (!descriptors_file.empty()) {
    // Real descriptors: the map of one saved map file, queried with the descriptors of another
    // (or, without --queries, its own: every 7th entry).
    auto matrix_of = [](const std::string& f) {
      recognition::SegmentMapConfig exact;  // the file's descriptors as stored (int8 codes: decoded)
      exact.descriptors.descriptor_storage = "float";
      const localization::MapFile m = localization::load_map_file(f, exact);
      DescriptorMatrix d(m.map.descriptor_dim(), static_cast<Eigen::Index>(m.map.size()));
      Eigen::Index c = 0;
      for (std::uint32_t i = 0; i < m.map.slots(); ++i)
        if (m.map.alive(i)) d.col(c++) = m.map.descriptor(i);
      return std::make_pair(d, m.descriptor.describe());
    };
    const auto [map, what] = matrix_of(descriptors_file);
    DescriptorMatrix q;
    if (!queries_file.empty()) {
      q = matrix_of(queries_file).first;
    } else {
      q.resize(map.rows(), (map.cols() + 6) / 7);
      for (Eigen::Index j = 0; j < q.cols(); ++j) q.col(j) = map.col(7 * j);
    }
    std::printf("\n%s: %s, %lld queries%s\n", descriptors_file.c_str(), what.c_str(), (long long)q.cols(),
                queries_file.empty() ? " (its own entries)" : (" from " + queries_file).c_str());
    {
      // The scale of the quantisation bound: distances of the queries to their neighbours (float).
      recognition::DescriptorIndexConfig fc;
      fc.descriptor_storage = "float";
      const auto r = recognition::DescriptorIndex(map, fc).knn(q, k);
      std::vector<double> d1, dk;
      for (const auto& nb : r) {
        if (nb.size() < 2) continue;
        d1.push_back(nb[nb[0].distance == 0.f ? 1 : 0].distance);  // a query that is a map entry: its next
        dk.push_back(nb.back().distance);
      }
      recognition::DescriptorIndexConfig ic;
      ic.descriptor_storage = "int8";
      ic.int8_fit_size = 1;
      std::printf("median distance to the nearest (non-identical) neighbour %.3f, to the %d-th %.3f; int8 error bound "
                  "(fitted to this map) %.4f\n", pct(d1, 0.5), k, pct(dk, 0.5),
                  recognition::DescriptorIndex(map, ic).quantiser().error_bound());
    }
    int8_header(local, k);
    float_vs_int8("saved map", map, q, k, 7);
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

// --scale: synthetic maps of n 64-d descriptors, a Gaussian mixture: n / 100 centres drawn from
// N(0, 1) per dimension, each entry a uniformly chosen centre + N(0, 0.3^2) per dimension; queries
// are random entries + N(0, 0.3^2) (a re-observed segment). Exact float (the oracle), exact int8
// and the approximate index (FAISS IVF-SQ8 above exact_below; one row per nprobe). Latency: median
// over `reps` calls of all `nq` queries at once (the localizer's call), per query, wall and thread CPU.
void scale(const std::vector<std::size_t>& sizes, const std::vector<int>& nprobes, int nlist, int training_size,
           int exact_below, std::size_t nq, std::size_t k, int reps, bool segment_map,
           const std::vector<std::string>& codecs, int pq_bytes, bool pq_tables) {
  using namespace recognition;
  const int dim = 64;
  std::printf("scale: %d-d Gaussian mixture (n/100 centres ~ N(0,1), members sigma 0.3), %zu queries, k = %zu, "
              "FAISS %s\n", dim, nq, k, have_faiss() ? "yes" : "no");
  std::printf("%10s %-22s %10s %12s %12s %10s %12s\n", "entries", "index", "build s", "wall us/q", "cpu us/q",
              "recall@k", "bytes/entry");
  for (const std::size_t n : sizes) {
    std::mt19937 rng(7);
    std::normal_distribution<float> g(0.f, 1.f), s(0.f, 0.3f);
    const std::size_t nc = std::max<std::size_t>(1, n / 100);
    DescriptorMatrix centres(dim, Eigen::Index(nc));
    for (Eigen::Index i = 0; i < centres.size(); ++i) centres.data()[i] = g(rng);
    std::uniform_int_distribution<std::size_t> pick(0, nc - 1), pick_entry(0, n - 1);
    DescriptorMatrix map(dim, Eigen::Index(n));
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t c = pick(rng);
      for (int d = 0; d < dim; ++d) map(d, Eigen::Index(i)) = centres(d, Eigen::Index(c)) + s(rng);
    }
    DescriptorMatrix queries(dim, Eigen::Index(nq));
    for (std::size_t j = 0; j < nq; ++j) {
      const std::size_t e = pick_entry(rng);
      for (int d = 0; d < dim; ++d) queries(d, Eigen::Index(j)) = map(d, Eigen::Index(e)) + s(rng);
    }
    std::vector<std::vector<Neighbor>> oracle;
    auto time_knn = [&](const std::string& label, double build_s, std::size_t bytes, auto&& knn) {
      std::vector<double> wall, cpu;
      std::vector<std::vector<Neighbor>> got;
      for (int r = 0; r < reps; ++r) {
        const double w0 = wall_ms(), c0 = cpu_ms();
        got = knn();
        cpu.push_back(cpu_ms() - c0);
        wall.push_back(wall_ms() - w0);
      }
      if (oracle.empty()) oracle = got;
      std::printf("%10zu %-22s %10.2f %12.1f %12.1f %10.4f %12.1f\n", n, label.c_str(), build_s,
                  1e3 * pct(wall, 0.5) / double(nq), 1e3 * pct(cpu, 0.5) / double(nq), recall_against(oracle, got),
                  double(bytes) / double(n));
      std::fflush(stdout);
    };
    for (const std::string storage : {"float", "int8"}) {
      DescriptorIndexConfig e;
      e.descriptor_storage = storage;
      const double t0 = wall_ms();
      DescriptorIndex idx(map, e);
      const double build = (wall_ms() - t0) / 1e3;
      time_knn("exact " + storage, build, idx.size() * (idx.bytes_per_descriptor() + sizeof(float)),
               [&] { return idx.knn(queries, k); });
    }
    if (segment_map) {
      // Whole maps (recognition::SegmentMap, the localizer's map) of the same descriptors, inserted one
      // by one as the online map grows (no duplicate rule: every segment kept): knn through the map,
      // and the memory of the map, index included: SegmentMap::memory_bytes() (entries, flags, centroids,
      // index) and the growth of the process's resident memory while it was built.
      std::vector<std::pair<std::string, std::string>> kinds{{"exact", ""}};
      if (have_faiss())
        for (const std::string& codes : codecs) kinds.emplace_back("faiss-ivf", codes);
      for (const auto& [type, codes] : kinds) {
        SegmentMapConfig mc;
        mc.duplicate_distance_m = 0;
        mc.index.type = type;
        if (!codes.empty()) mc.index.codes = codes;
        mc.index.pq_bytes = pq_bytes;
        mc.index.pq_precomputed_tables = pq_tables;
        mc.index.nlist = nlist;
        mc.index.training_size = training_size;
        mc.index.exact_below = int(std::min<std::size_t>(n, std::size_t(exact_below)));
        mc.index.nprobe = nprobes.empty() ? 8 : nprobes.front();
        const std::string label = codes.empty() ? type : type + " " + codes;
        const std::size_t rss0 = resident_bytes();
        const double t0 = wall_ms();
        auto sm = std::make_unique<SegmentMap>(dim, mc);
        for (std::size_t i = 0; i < n; ++i) {
          MapSegment seg;
          seg.id = i;
          seg.centroid = Eigen::Vector3d(double(i % 1000), double(i / 1000), 0);
          seg.num_points = 100;
          sm->insert(std::move(seg), map.col(Eigen::Index(i)));
        }
        const double build = (wall_ms() - t0) / 1e3;
        const std::size_t rss = resident_bytes() - rss0;
        time_knn("SegmentMap " + label + " np " + std::to_string(mc.index.nprobe), build, sm->index().memory_bytes(),
                 [&] { return sm->knn(queries, k); });
        std::printf("%10s %-22s index %.1f B, map %.1f B (SegmentMap::memory_bytes), resident growth %.1f B a segment\n",
                    "", ("  memory " + label).c_str(), double(sm->index().memory_bytes()) / double(n),
                    double(sm->memory_bytes()) / double(n), double(rss) / double(n));
        std::fflush(stdout);
      }
    }
    if (!have_faiss()) continue;
    for (const std::string& codes : codecs) {
      ApproximateIndexConfig c;
      c.type = "faiss-ivf";
      c.codes = codes;
      c.pq_bytes = pq_bytes;
      c.pq_precomputed_tables = pq_tables;
      c.nlist = nlist;
      c.training_size = training_size;
      c.exact_below = int(std::min<std::size_t>(n, std::size_t(exact_below)));
      const int lists = std::max(1, std::min(nlist, std::min(training_size, c.exact_below) / 39));
      const double t0 = wall_ms();
      ApproximateIndex first(dim, c);
      first.add_all(map);
      const double build = (wall_ms() - t0) / 1e3;
      for (const int np : nprobes) {
        ApproximateIndex idx = first;  // the same lists, searched with nprobe np
        idx.set_nprobe(np);
        time_knn("ivf" + std::to_string(lists) + " " + (codes == "pq" ? "pq" + std::to_string(pq_bytes) : codes) +
                     " np " + std::to_string(np),
                 build, idx.memory_bytes(), [&] { return idx.knn(queries, k); });
      }
    }
  }
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App cli{"Per-scan latency of segment-based localization", "bench_localization"};
  std::string root, sequence = "00", model, descriptors_file, queries_file;
  int map_scans = 0, count = 0, repeat = 1;
  bool only_kernels = false, segment_map = false;
  cli.add_option("--kitti", root, "KITTI-format folder");
  cli.add_option("--sequence", sequence)->capture_default_str();
  cli.add_option("--map-scans", map_scans, "Scans that build the map (0: every scan, queried again)");
  cli.add_option("--count", count, "Query scans timed (0: all remaining)");
  cli.add_option("--repeat", repeat, "Runs over the queries")->capture_default_str();
  cli.add_option("--model", model, "TorchScript model (CNN descriptor); default: eigenvalue features");
  cli.add_flag("--kernels", only_kernels, "Only time kNN and verification against map size");
  cli.add_option("--descriptors", descriptors_file, "--kernels: also float vs int8 kNN over this map file's descriptors");
  cli.add_option("--queries", queries_file, "--kernels: query with this map file's descriptors (default: every 7th map entry)");
  std::vector<std::size_t> scale_sizes;
  std::vector<int> nprobes{8, 16, 32, 64};
  int nlist = 1024, scale_queries = 200, training_size = 65536, exact_below = 100000;
  cli.add_option("--training-size", training_size, "--scale: FAISS training sample")->capture_default_str();
  cli.add_option("--exact-below", exact_below, "--scale: FAISS index trained at this size (at most the map size)")
      ->capture_default_str();
  cli.add_option("--scale", scale_sizes, "Only the synthetic scale benchmark at these map sizes (comma-separated)")
      ->delimiter(',');
  cli.add_option("--nprobe", nprobes, "--scale: FAISS nprobe values")->delimiter(',')->capture_default_str();
  cli.add_option("--nlist", nlist, "--scale: FAISS inverted lists")->capture_default_str();
  std::vector<std::string> codecs{"sq8"};
  int pq_bytes = 32;
  bool pq_tables = false;
  cli.add_flag("--pq-tables", pq_tables, "--scale: map.index.pq_precomputed_tables");
  cli.add_option("--codes", codecs, "--scale: FAISS codes (map.index.codes: sq8, pq)")->delimiter(',')->capture_default_str();
  cli.add_option("--pq-bytes", pq_bytes, "--scale: map.index.pq_bytes for --codes pq")->capture_default_str();
  cli.add_option("--scale-queries", scale_queries, "--scale: queries")->capture_default_str();
  cli.add_flag("--segment-map", segment_map,
               "--scale: also whole SegmentMaps (map.index.type exact and faiss-ivf, nprobe the first --nprobe): "
               "latency, recall and memory a segment");
  CLI11_PARSE(cli, argc, argv);
  try {
    if (!scale_sizes.empty()) {
      scale(scale_sizes, nprobes, nlist, training_size, exact_below, std::size_t(scale_queries), 64, 5, segment_map,
            codecs, pq_bytes, pq_tables);
      return 0;
    }
    if (only_kernels || root.empty()) {
      kernels(descriptors_file, queries_file);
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
