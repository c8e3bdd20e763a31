#include "eval_scan_pairs.hpp"

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <sstream>

#include "segmap/app/progress.hpp"
#include "segmap/common/error.hpp"
#include "segmap/description/cnn_descriptor.hpp"
#include "segmap/description/segment_describer.hpp"
#include "segmap/evaluation/scan_pairs.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/io/kitti.hpp"
#include "segmap/io/npy.hpp"

namespace segmap::app {

namespace fs = std::filesystem;
using evaluation::ScanPair;
using evaluation::SpanSegments;

namespace {

struct ScanPairEvalConfig {
  segmentation::SegmentationPipelineConfig segmentation;
  double segment_distance_m = 2.0;
  double pairs_within_m = 15.0;
  std::int32_t min_frame_gap = 1;
  bool labels = true;
  bool write_descriptors = false;
  bool l2_normalized = false;
  description::CnnDescriberConfig cnn;
  description::EigenDescriberConfig eigen;

  template <class V>
  void visit(V& v) {
    v.section("segmentation", segmentation,
              "Segmentation of each side of a pair: segmap-localize's (configs/segmentation/kitti.yaml's) defaults.");
    v.field("segment_distance_m", segment_distance_m,
            "Segments of the two sides correspond when their centroids are mutual nearest neighbours within this "
            "[m].",
            {0.01, 100.0});
    v.field("pairs_within_m", pairs_within_m,
            "Without --pairs: every pair of scans of --sequence whose sensor positions lie within this [m].",
            {0.01, 1e6});
    v.field("min_frame_gap", min_frame_gap, "Without --pairs: frames of a pair at least this far apart in number.",
            {1, 100000000});
    v.field("labels", labels, "Read SemanticKITTI labels where present (the class of each query in the CSV).");
    v.field("write_descriptors", write_descriptors,
            "Write every segment's descriptor as OUT/descriptors-NAME.npy (float32, one row per line of "
            "OUT/segments.csv: the span, segment id, size and centroid) for analysis with numpy.");
    v.field("l2_normalized", l2_normalized,
            "Also score every CNN descriptor scaled to unit length, as NAME-l2: retrieval by direction only (a "
            "zero descriptor stays zero).");
    v.section("cnn", cnn, "The TorchScript describer.");
    v.section("eigen", eigen, "The eigenvalue baseline: segmap-localize's 'eigen' descriptor.");
  }
};

struct Describer {
  std::string name;
  std::unique_ptr<description::SegmentDescriber> impl;  // null: the unit-length copy of describer `source`
  std::size_t source = 0;
  std::size_t nonfinite = 0;  // segments whose descriptor is not finite
  int dim = 0;
};

std::string fmt(const char* f, double x) {
  char b[64];
  std::snprintf(b, sizeof b, f, x);
  return b;
}

// One side of a pair, segmented once however many pairs name it.
struct Side {
  SpanSegments segments;
  std::vector<DescriptorMatrix> descriptors;  // one per describer
};

// "kitti" for "../shared/kitti/" : the folder's own name, for tables.
std::string folder_name(const std::string& path) {
  fs::path p = fs::path(path).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  return p.filename().string();
}

struct PairJob {
  std::size_t dataset = 0;
  ScanPair pair;
};

}  // namespace

void add_scan_pair_options(CLI::App& sub, ScanPairOptions& o) {
  add_common_options(sub, o.common);
  sub.add_option("--kitti", o.kitti, "KITTI-layout folder with poses (repeatable; each with its --pairs)")->required();
  sub.add_option("--pairs", o.pairs,
                 "Pair list of the --kitti folder in the same position: lines 'SEQUENCE A B', A and B a frame (15) "
                 "or frames accumulated in one local map (0-5); without it, every pair of scans of --sequence "
                 "within pairs_within_m");
  sub.add_option("--sequence", o.sequence, "Without --pairs: the sequence")->capture_default_str();
  sub.add_option("--model", o.models, "NAME=model.pt, a TorchScript model exported by segmap-train (repeatable)");
  sub.add_option("--baseline", o.baselines, "Handcrafted baseline to include: eigen (repeatable)");
  sub.add_option("--out", o.out, "Output folder")->capture_default_str()
      ->check(segmap::app::output_check(segmap::io::OutputKind::Folder));
}

int run_scan_pairs(const ScanPairOptions& o) {
  ScanPairEvalConfig cfg;
  if (load_or_print(o.common, cfg)) return 0;
  if (o.models.empty() && o.baselines.empty())
    throw ConfigError("nothing to evaluate: give --model NAME=FILE and/or --baseline eigen");
  if (!o.pairs.empty() && o.pairs.size() != o.kitti.size())
    throw ConfigError("give one --pairs for every --kitti (" + std::to_string(o.kitti.size()) + " folders, " +
                      std::to_string(o.pairs.size()) + " pair lists), or none");
  io::require_writable_dir(o.out);

  std::vector<Describer> describers;
  for (const auto& b : o.baselines) {
    if (b != "eigen") throw ConfigError("--baseline " + b + ": unknown (available: eigen)");
    describers.push_back({"eigen", description::make_eigen_describer(cfg.eigen)});
  }
  for (const auto& m : o.models) {
    const auto eq = m.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == m.size())
      throw ConfigError("--model " + m + ": expected NAME=FILE");
    describers.push_back({m.substr(0, eq), description::make_cnn_describer(m.substr(eq + 1), cfg.cnn)});
    if (cfg.l2_normalized) describers.push_back({m.substr(0, eq) + "-l2", nullptr, describers.size() - 1});
  }
  for (auto& d : describers) d.dim = d.impl ? d.impl->dim() : describers[d.source].impl->dim();

  // Open every folder and list every pair before any scan is read: a bad pair list fails at once.
  io::KittiReaderConfig kcfg;
  std::vector<std::map<std::string, io::KittiSequence>> sequences(o.kitti.size());
  auto sequence_of = [&](std::size_t d, const std::string& id) -> const io::KittiSequence& {
    auto it = sequences[d].find(id);
    if (it == sequences[d].end()) {
      auto seq = io::KittiSequence::open(o.kitti[d], id, kcfg);
      if (!seq.has_poses()) throw InputError(seq.poses_path().string() + ": no poses; scan pairs need the pose of every scan");
      it = sequences[d].emplace(id, std::move(seq)).first;
    }
    return it->second;
  };
  std::vector<PairJob> jobs;
  for (std::size_t d = 0; d < o.kitti.size(); ++d) {
    std::vector<ScanPair> list;
    if (!o.pairs.empty()) {
      list = evaluation::parse_scan_pairs(io::read_file(o.pairs[d]), o.pairs[d]);
    } else {
      const auto& seq = sequence_of(d, o.sequence);
      std::vector<std::size_t> frames;
      std::vector<Eigen::Vector3d> positions;
      for (std::size_t f : seq.frames())
        if (f < seq.num_poses()) frames.push_back(f), positions.push_back(seq.pose_velo(f).translation());
      list = evaluation::scan_pairs_within(o.sequence, frames, positions, cfg.pairs_within_m,
                                           std::size_t(cfg.min_frame_gap));
      if (list.empty())
        throw InputError(o.kitti[d] + ": no two scans of sequence " + o.sequence + " lie within " +
                         fmt("%g", cfg.pairs_within_m) + " m of each other (pairs_within_m)");
    }
    for (const auto& p : list) {
      const auto& seq = sequence_of(d, p.sequence);
      for (const auto* s : {&p.a, &p.b})
        for (std::size_t f = s->first; f <= s->last; ++f)
          if (const bool exists = std::binary_search(seq.frames().begin(), seq.frames().end(), f);
              !exists || f >= seq.num_poses())
            throw InputError((o.pairs.empty() ? o.kitti[d] : o.pairs[d]) + ": pair '" + p.text() + "': scan " +
                             std::to_string(f) +
                             (exists ? " has no pose in " + seq.poses_path().string()
                                     : " does not exist in " + seq.sequence_dir().string()));
      jobs.push_back({d, p});
    }
  }

  std::map<std::tuple<std::size_t, std::string, evaluation::ScanSpan>, Side> sides;
  for (const auto& j : jobs)
    for (const auto* s : {&j.pair.a, &j.pair.b}) sides.try_emplace({j.dataset, j.pair.sequence, *s});
  Progress bar("segment and describe", sides.size(), "spans");
  for (auto& [key, side] : sides) {
    const auto& [d, id, span] = key;
    side.segments = evaluation::segment_span(sequence_of(d, id), span, cfg.segmentation, cfg.labels);
    std::vector<const std::vector<Eigen::Vector3f>*> pts;
    for (const auto& s : side.segments.segments) pts.push_back(&s.points);
    for (auto& desc : describers) {
      if (!desc.impl) {  // unit length, a zero descriptor left as it is
        DescriptorMatrix m = side.descriptors[desc.source];
        for (Eigen::Index c = 0; c < m.cols(); ++c)
          if (const float n = m.col(c).norm(); n > 0) m.col(c) /= n;
        side.descriptors.push_back(std::move(m));
      } else {
        side.descriptors.push_back(pts.empty() ? DescriptorMatrix(desc.dim, 0) : desc.impl->describe(pts));
      }
      const auto& m = side.descriptors.back();
      for (Eigen::Index c = 0; c < m.cols(); ++c) desc.nonfinite += !m.col(c).allFinite();
    }
    bar.add();
  }
  bar.finish();

  const bool any_labels = std::any_of(sides.begin(), sides.end(), [](const auto& kv) { return !kv.second.segments.classes.empty(); });
  std::string pairs_csv =
      "descriptor,dataset,sequence,a,b,segments_a,segments_b,correspondences,queries,median_rank,top1,top5,chance_top1\n";
  std::string queries_csv =
      "descriptor,dataset,sequence,a,b,direction,query_segment,partner_segment,query_points,query_range_m,"
      "centroid_distance_m,class,rank,candidates\n";
  std::ostringstream table, overall;
  table << "| pair | segments a / b | correspondences";
  for (const auto& desc : describers) table << " | " << desc.name << " top-1 / top-5 / median rank";
  table << " |\n| ---  | --- | ---";
  for (std::size_t k = 0; k < describers.size(); ++k) table << " | ---";
  table << " |\n";
  std::vector<std::vector<evaluation::PairQuery>> all(describers.size());
  std::vector<std::map<SegmentClass, std::vector<evaluation::PairQuery>>> by_class(describers.size());
  // By how much the two segments of a correspondence differ in size (points): a view of a part against the
  // whole, or a segment the other scan splits or merges.
  std::vector<std::array<std::vector<evaluation::PairQuery>, 2>> by_size(describers.size());
  std::size_t total_correspondences = 0;
  for (const auto& j : jobs) {
    const Side& a = sides.at({j.dataset, j.pair.sequence, j.pair.a});
    const Side& b = sides.at({j.dataset, j.pair.sequence, j.pair.b});
    const auto corr = evaluation::pair_segments_by_centroid(a.segments.centroids, b.segments.centroids,
                                                            cfg.segment_distance_m);
    total_correspondences += corr.size();
    const std::string dataset = folder_name(o.kitti[j.dataset]);
    table << "| " << dataset << " " << j.pair.text() << " | " << a.segments.segments.size() << " / "
          << b.segments.segments.size() << " | " << corr.size();
    for (std::size_t k = 0; k < describers.size(); ++k) {
      const auto q = evaluation::rank_pair(a.segments, b.segments, corr, a.descriptors[k], b.descriptors[k]);
      const auto s = evaluation::summarize_ranks(q);
      pairs_csv += describers[k].name + "," + dataset + "," + j.pair.sequence + "," + j.pair.a.text() + "," +
                   j.pair.b.text() + "," + std::to_string(a.segments.segments.size()) + "," +
                   std::to_string(b.segments.segments.size()) + "," + std::to_string(corr.size()) + "," +
                   std::to_string(s.queries) + "," + fmt("%.1f", s.median_rank) + "," + fmt("%.4f", s.top1) + "," +
                   fmt("%.4f", s.top5) + "," + fmt("%.4f", s.chance_top1) + "\n";
      table << " | " << (s.queries ? fmt("%.2f", s.top1) + " / " + fmt("%.2f", s.top5) + " / " + fmt("%.1f", s.median_rank)
                                   : std::string("-"));
      for (const auto& x : q) {
        const Side& qs = x.a_to_b ? a : b;
        const Side& ps = x.a_to_b ? b : a;
        const auto& seg = qs.segments.segments[x.query];
        const SegmentClass cls = qs.segments.classes.empty() ? SegmentClass::kOther : qs.segments.classes[x.query];
        queries_csv += describers[k].name + "," + dataset + "," + j.pair.sequence + "," + j.pair.a.text() + "," +
                       j.pair.b.text() + "," + (x.a_to_b ? "a->b" : "b->a") + "," + std::to_string(seg.id) + "," +
                       std::to_string(ps.segments.segments[x.partner].id) + "," + std::to_string(seg.points.size()) +
                       "," + fmt("%.2f", (seg.centroid - qs.segments.sensor_position).norm()) + "," +
                       fmt("%.3f", x.centroid_distance_m) + "," +
                       (qs.segments.classes.empty() ? "" : segment_class_name(cls)) + "," + std::to_string(x.rank) +
                       "," + std::to_string(x.candidates) + "\n";
        if (!qs.segments.classes.empty()) by_class[k][cls].push_back(x);
        const double np = double(ps.segments.segments[x.partner].points.size()), nq = double(seg.points.size());
        by_size[k][std::max(np, nq) >= 2.0 * std::min(np, nq)].push_back(x);
      }
      all[k].insert(all[k].end(), q.begin(), q.end());
    }
    table << " |\n";
  }

  overall << "| descriptor | queries | top-1 | top-5 | median rank | chance top-1 | non-finite descriptors |\n"
          << "| --- | --- | --- | --- | --- | --- | --- |\n";
  std::string overall_csv = "descriptor,class,queries,median_rank,top1,top5,chance_top1\n";
  std::ostringstream size_table;
  size_table << "| descriptor | queries, sizes within 2x | top-1 | queries, sizes 2x or more apart | top-1 |\n"
             << "| --- | --- | --- | --- | --- |\n";
  for (std::size_t k = 0; k < describers.size(); ++k) {
    const auto s = evaluation::summarize_ranks(all[k]);
    overall << "| " << describers[k].name << " | " << s.queries << " | " << fmt("%.3f", s.top1) << " | "
            << fmt("%.3f", s.top5) << " | " << fmt("%.1f", s.median_rank) << " | " << fmt("%.3f", s.chance_top1)
            << " | " << describers[k].nonfinite << " |\n";
    auto row = [&](const std::string& cls, const evaluation::RankSummary& r) {
      overall_csv += describers[k].name + "," + cls + "," + std::to_string(r.queries) + "," + fmt("%.1f", r.median_rank) +
                     "," + fmt("%.4f", r.top1) + "," + fmt("%.4f", r.top5) + "," + fmt("%.4f", r.chance_top1) + "\n";
    };
    row("all", s);
    for (const auto& [cls, q] : by_class[k]) row(segment_class_name(cls), evaluation::summarize_ranks(q));
    const auto within = evaluation::summarize_ranks(by_size[k][0]), apart = evaluation::summarize_ranks(by_size[k][1]);
    row("sizes-within-2x", within);
    row("sizes-2x-apart", apart);
    size_table << "| " << describers[k].name << " | " << within.queries << " | " << fmt("%.3f", within.top1) << " | "
               << apart.queries << " | " << fmt("%.3f", apart.top1) << " |\n";
    if (describers[k].nonfinite)
      warn("descriptor '" + describers[k].name + "': " + std::to_string(describers[k].nonfinite) +
           " segments have a non-finite descriptor (ranked last as queries, counted against every partner)");
  }
  if (total_correspondences == 0)
    throw InputError("no segments of any pair correspond (centroids within segment_distance_m = " +
                     fmt("%g", cfg.segment_distance_m) + " m): nothing to score; are the poses those of the scans?");

  std::ostringstream md;
  md << "# Retrieval between the segments of scan pairs\n\n"
     << jobs.size() << " pairs of " << o.kitti.size() << " folder(s); segments correspond when their centroids are "
     << "mutual nearest neighbours within " << fmt("%g", cfg.segment_distance_m) << " m after the poses; each "
     << "correspondence is two queries, each segment ranked among the other side's segments by descriptor distance "
     << "(ties count against it; rank 1 is best).\n\n"
     << overall.str() << "\nBy how much the corresponding segments differ in size (points; 2x or more: a view of a part "
     << "against the whole, or a segment the other side splits or merges):\n\n"
     << size_table.str() << "\n" << table.str();
  if (any_labels) md << "\nBy the query's class (SemanticKITTI labels): scan_pairs_overall.csv.\n";
  const fs::path out(o.out);
  if (cfg.write_descriptors) {
    std::string segments_csv = "dataset,sequence,span,segment,points,class,x,y,z\n";
    for (std::size_t k = 0; k < describers.size(); ++k) {
      std::vector<float> rows;
      for (const auto& [key, side] : sides) {
        const auto& m = side.descriptors[k];
        for (Eigen::Index c = 0; c < m.cols(); ++c) rows.insert(rows.end(), m.col(c).data(), m.col(c).data() + m.rows());
        if (k > 0) continue;
        const auto& [d, id, span] = key;
        for (std::size_t i = 0; i < side.segments.segments.size(); ++i) {
          const auto& seg = side.segments.segments[i];
          segments_csv += folder_name(o.kitti[d]) + "," + id + "," + span.text() + "," + std::to_string(seg.id) + "," +
                          std::to_string(seg.points.size()) + "," +
                          (side.segments.classes.empty() ? "" : segment_class_name(side.segments.classes[i])) + "," +
                          fmt("%.3f", seg.centroid.x()) + "," + fmt("%.3f", seg.centroid.y()) + "," +
                          fmt("%.3f", seg.centroid.z()) + "\n";
        }
      }
      const std::size_t dim = std::size_t(describers[k].dim);
      io::write_npy_float32(out / ("descriptors-" + describers[k].name + ".npy"), rows.data(), rows.size() / dim, dim);
    }
    io::write_file_atomic(out / "segments.csv", segments_csv);
  }
  io::write_file_atomic(out / "scan_pairs.csv", pairs_csv);
  io::write_file_atomic(out / "scan_pair_queries.csv", queries_csv);
  io::write_file_atomic(out / "scan_pairs_overall.csv", overall_csv);
  io::write_file_atomic(out / "scan_pairs.md", md.str());
  std::printf("%s", md.str().c_str());
  std::string script = SEGMAP_PLOT_SCAN_PAIRS_SCRIPT;
  if (!fs::exists(script))  // an installed program: the script beside it, in ../share/segmap
    script = (fs::read_symlink("/proc/self/exe").parent_path() / "../share/segmap/plot_scan_pairs.py").string();
  if (run_python_script(script, {out.string()})) std::printf("\nwrote %s/scan_pairs.png and the CSVs\n", out.c_str());
  return 0;
}

}  // namespace segmap::app
