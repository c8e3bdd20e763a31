// segmap-dataset: segments and ground-truth correspondences from KITTI-format sequences, in HDF5.
//
//   segmap-dataset extract --kitti DIR --sequences 00,05 --config configs/dataset/kitti.yaml --out data.h5
//   segmap-dataset info data.h5
//   segmap-dataset merge a.h5 b.h5 --out c.h5
//   segmap-dataset seal data.h5            (give a trusted file without one its checksum block)
//   segmap-dataset export-ply data.h5 --segment ID --out seg.ply

#include <cstdio>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "dataset_merge.hpp"
#include "extraction.hpp"
#include "segmap/app/cli.hpp"
#include "segmap/app/scan_source.hpp"
#include "segmap/app/progress.hpp"
#include "segmap/common/error.hpp"
#include "segmap/io/cloud_export.hpp"
#include "segmap/io/atomic_file.hpp"

using namespace segmap;
namespace fs = std::filesystem;

namespace {

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

void print_stats(const dataset::SegmentDataset& d) {
  std::printf("%-10s %8s %13s %8s %16s\n", "sequence", "tracks", "observations", "classes", "correspondences");
  std::size_t t = 0, o = 0, c = 0;
  for (const auto& s : tools::sequence_stats(d)) {
    std::printf("%-10s %8zu %13zu %8zu %16zu\n", s.name.c_str(), s.tracks, s.observations, s.classes,
                s.correspondences);
    t += s.tracks, o += s.observations, c += s.correspondences;
  }
  std::size_t trained = 0, val = 0;
  for (const auto& x : d.observations) {
    trained += x.class_id >= 0;
    val += x.class_id >= 0 && x.split == dataset::Split::kValidation;
  }
  std::printf("%-10s %8zu %13zu %8d %16zu\n", "total", t, o, d.num_classes, c);
  std::printf("observations with a class: %zu (%zu validation); observations per track: %.1f\n", trained, val,
              t ? double(o) / double(t) : 0.0);
}

// Parts of an interrupted extraction are kept next to the output and reused when the config matches.
fs::path part_path(const fs::path& out, const std::string& seq) {
  return out.string() + ".parts/" + seq + ".h5";
}

int extract(const app::CommonOptions& common, app::ScanSourceOptions source, const std::string& sequences,
            const std::string& out, const std::string& report) {
  tools::ExtractionConfig cfg;
  if (app::load_or_print(common, cfg)) return 0;
  const std::string& root = source.kitti;
  if (root.empty() && source.scans.empty() && source.bag.empty())
    throw ConfigError("extract: --kitti DIR (with --sequences), --scans DIR or --bag FILE is required");
  if (out.empty()) throw ConfigError("extract: --out FILE.h5 is required");
  // A folder of scans or a bag is one drive, named after the folder or the bag.
  std::optional<io::KittiSequence> drive;
  if (root.empty()) drive = app::open_scan_source(source, tools::reader_config(cfg));
  const auto seqs = drive ? std::vector<std::string>{drive->sequence()} : split_list(sequences);
  if (seqs.empty()) throw ConfigError("extract: --sequences needs at least one id, e.g. 00,05");
  const std::string config_yaml = app::to_yaml(cfg);

  std::vector<dataset::SegmentDataset> parts;
  for (const auto& s : seqs) {
    const fs::path part = part_path(out, s);
    if (fs::exists(part)) {
      try {
        auto d = dataset::read_hdf5(part);
        if (d.config_yaml == config_yaml && d.sequences.size() == 1) {
          std::fprintf(stderr, "sequence %s: reusing %s from an interrupted run\n", s.c_str(), part.c_str());
          parts.push_back(std::move(d));
          continue;
        }
      } catch (const InputError&) {
      }
    }
    if (!drive) source.sequence = s;
    const auto seq = drive ? *drive : app::open_scan_source(source, tools::reader_config(cfg));
    app::Progress bar("extract " + s, seq.frames().size(), "scans");
    const std::string origin = drive ? fs::absolute(seq.sequence_dir()).string() : fs::absolute(root).string();
    auto d = tools::extract_sequence(seq, origin, cfg, [&](std::size_t done, std::size_t total) {
      (void)total;
      bar.set(done);
    });
    bar.finish();
    for (const std::string& m : seq.scan_problems().messages()) app::warn("sequence " + s + ": " + m);
    d.config_yaml = config_yaml;
    dataset::write_hdf5(part, d);
    parts.push_back(std::move(d));
  }
  auto data = tools::merge_datasets(parts);
  data.config_yaml = config_yaml;
  std::fprintf(stderr, "ground truth: convex hulls of candidate pairs...\n");
  const auto candidates = tools::add_ground_truth(data, cfg);
  dataset::write_hdf5(out, data);
  std::error_code ec;
  fs::remove_all(out + ".parts", ec);

  print_stats(data);
  std::printf("candidate pairs (complete observations within %.1f m, > %.0f s apart): %zu\n",
              cfg.correspondences.max_centroid_distance_m, cfg.correspondences.min_time_gap_s, candidates.size());
  bool labelled = false;
  for (const auto& o : data.observations) labelled |= o.instance != 0;
  if (labelled) {
    std::string csv = "min_jaccard,accepted,true_positives,same_instance_candidates,precision,recall\n";
    std::printf("ground truth against instance labels:\n%12s %9s %10s %8s\n", "min_jaccard", "accepted", "precision",
                "recall");
    for (const auto& q : tools::ground_truth_quality(data, candidates, {0.1, 0.2, 0.3, 0.4, 0.5})) {
      std::printf("%12.1f %9zu %10.3f %8.3f\n", q.threshold, q.accepted, q.precision(), q.recall());
      char line[160];
      std::snprintf(line, sizeof line, "%.2f,%zu,%zu,%zu,%.6f,%.6f\n", q.threshold, q.accepted, q.true_positives,
                    q.same_instance_candidates, q.precision(), q.recall());
      csv += line;
    }
    if (!report.empty()) io::write_file_atomic(report, csv);
  }
  std::printf("wrote %s\n", out.c_str());
  return 0;
}

int info(const std::string& file) {
  const auto d = dataset::read_hdf5(file);
  std::printf("file:            %s\n", file.c_str());
  std::printf("schema version:  %d\n", dataset::kSchemaVersion);
  std::size_t points = 0;
  std::map<std::string, std::size_t> by_class;
  for (const auto& o : d.observations) {
    points += o.points.size();
    ++by_class[segment_class_name(o.segment_class)];
  }
  std::printf("sequences:       %zu\n", d.sequences.size());
  for (const auto& s : d.sequences) std::printf("  %s (%s)\n", s.name.c_str(), s.source.c_str());
  std::printf("points:          %zu\n", points);
  std::printf("observations by semantic class:");
  for (const auto& kv : by_class) std::printf(" %s %zu", kv.first.c_str(), kv.second);
  std::printf("\nmerge events:    %zu\n", d.merges.size());
  print_stats(d);
  return 0;
}

int merge(const std::vector<std::string>& inputs, const std::string& out) {
  if (inputs.size() < 2) throw ConfigError("merge: give at least two input files");
  if (out.empty()) throw ConfigError("merge: --out FILE.h5 is required");
  for (std::size_t i = 0; i < inputs.size(); ++i)
    for (std::size_t j = 0; j < i; ++j) {
      std::error_code ec;
      if (inputs[i] == inputs[j] || fs::equivalent(inputs[i], inputs[j], ec))
        throw ConfigError(inputs[i] + ": is given twice to merge (as input " + std::to_string(j + 1) + " and " +
                          std::to_string(i + 1) + "): the files of a merge are distinct datasets");
    }
  std::vector<dataset::SegmentDataset> parts;
  for (const auto& f : inputs) parts.push_back(dataset::read_hdf5(f));
  const auto m = tools::merge_datasets(parts);
  dataset::write_hdf5(out, m);
  print_stats(m);
  std::printf("wrote %s\n", out.c_str());
  return 0;
}

int export_ply(const std::string& file, std::int64_t track, const std::string& seq_name, const std::string& out) {
  const auto d = dataset::read_hdf5(file);
  std::int64_t seq = -1;
  for (std::size_t i = 0; i < d.sequences.size(); ++i)
    if (seq_name.empty() || d.sequences[i].name == seq_name) {
      seq = static_cast<std::int64_t>(i);
      break;
    }
  if (seq < 0) throw InputError(file + ": no sequence '" + seq_name + "'");
  // All observations of the track, world frame, coloured by observation (older = darker).
  std::vector<const dataset::SegmentObservation*> obs;
  for (const auto& o : d.observations)
    if (o.sequence == seq && o.track == track) obs.push_back(&o);
  if (obs.empty())
    throw InputError(file + ": sequence " + d.sequences[static_cast<std::size_t>(seq)].name + " has no segment " +
                     std::to_string(track));
  // One "segment" per observation (its index along the track: 0 is the first, smallest one), through
  // the one point-cloud writer of the project (binary PLY or PCD by extension).
  std::size_t n = 0;
  std::vector<io::ExportSegment> parts;
  for (std::size_t k = 0; k < obs.size(); ++k) {
    parts.push_back({static_cast<std::uint32_t>(k), obs[k]->world_points()});
    n += obs[k]->points.size();
  }
  io::write_segments(out, parts);
  std::printf("wrote %s: segment %lld, %zu observations, %zu points\n", out.c_str(), static_cast<long long>(track),
              obs.size(), n);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Segment datasets with ground-truth correspondences, from KITTI sequences, folders of scans or bags, "
               "in HDF5.",
               "segmap-dataset"};
  app.require_subcommand(1);
  app::CommonOptions common;
  app::ScanSourceOptions source;
  std::string sequences = "00", out, report, file, seq_name;
  std::vector<std::string> inputs;
  std::int64_t segment = -1;

  auto* ex = app.add_subcommand("extract", "Run segmentation over sequences, compute ground truth, write HDF5");
  app::add_common_options(*ex, common);
  ex->add_option("--kitti", source.kitti, "KITTI dataset folder (holds sequences/ and poses/)");
  ex->add_option("--sequences", sequences, "With --kitti: comma-separated sequence ids")->capture_default_str();
  app::add_scan_source_options(*ex, source, "", /*kitti_options=*/false);
  ex->add_option("--out", out, "Output HDF5 file")
      ->check(segmap::app::output_check(segmap::io::OutputKind::File));
  ex->add_option("--report", report, "Also write the ground-truth quality table (CSV) here");

  auto* in = app.add_subcommand("info", "Counts and schema of a dataset file");
  in->add_option("file", file, "HDF5 dataset")->required();

  auto* mg = app.add_subcommand("merge", "Concatenate dataset files");
  mg->add_option("inputs", inputs, "Input HDF5 files")->required();
  mg->add_option("--out", out, "Output HDF5 file")->required()
      ->check(segmap::app::output_check(segmap::io::OutputKind::File));

  auto* sl = app.add_subcommand("seal", "Give trusted dataset files the checksum block that readers require "
                                        "(files of another writer or of segmap before the block; edited files)");
  sl->add_option("inputs", inputs, "HDF5 dataset files, sealed in place")->required();

  auto* ep = app.add_subcommand("export-ply", "Write all observations of one segment track as a PLY or PCD point cloud, one colour per observation");
  ep->add_option("file", file, "HDF5 dataset")->required();
  ep->add_option("--segment", segment, "Track id")->required();
  ep->add_option("--sequence", seq_name, "Sequence name (default: the first)");
  ep->add_option("--out", out, "Output PLY file (default: segment_<ID>.ply)")
      ->check(segmap::app::output_check(segmap::io::OutputKind::File));

  return app::run(app, argc, argv, [&] {
    app::set_verbose(common.verbose);
    if (ex->parsed()) return extract(common, source, sequences, out, report);
    if (in->parsed()) return info(file);
    if (mg->parsed()) return merge(inputs, out);
    if (sl->parsed()) {
      for (const auto& f : inputs) {
        dataset::seal_hdf5(f);
        std::printf("sealed %s\n", f.c_str());
      }
      return 0;
    }
    return export_ply(file, segment, seq_name, out.empty() ? "segment_" + std::to_string(segment) + ".ply" : out);
  });
}
