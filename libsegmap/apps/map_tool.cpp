// segmap-map: map files (localization/map_file.hpp, written by segmap-localize --save-map) from the
// command line: what a map holds (info), several maps in one (merge), a part of one (subset), its
// descriptors in another storage (convert), and its segments for viewers and scripts (export).
// The work is done by localization/map_tools.hpp; docs/localization.md, "segmap-map: map files from
// the command line".

#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>

#include "segmap/app/cli.hpp"
#include "segmap/app/yaml_config.hpp"
#include "segmap/common/error.hpp"
#include "segmap/io/semantic_classes.hpp"
#include "segmap/localization/map_tools.hpp"

using namespace segmap;
using namespace segmap::localization;
namespace fs = std::filesystem;

namespace {

// Refused before any work: an output path that is a folder.
void check_output(const fs::path& out) {
  if (fs::is_directory(out)) throw OutputError(out.string() + ": is a folder; give the name of the file to write");
}

// --storage and --nlist (which only a FAISS index has).
std::optional<StorageOptions> storage_option(const std::string& storage, int nlist) {
  const std::optional<StorageOptions> out =
      storage.empty() ? std::nullopt : std::optional<StorageOptions>(StorageOptions{parse_storage(storage, "--storage"), nlist});
  if (nlist > 0 && (!out || out->storage != DescriptorStorage::kFaissIvf))
    throw ConfigError("--nlist " + std::to_string(nlist) + ": only with --storage faiss-ivf");
  return out;
}

void save(const fs::path& out, const MapFile& file) {
  save_map_file(out, file.map, file.descriptor, file.scan_poses, file.with_points, file.producer);
  std::printf("wrote %s: %zu segments, %zu scan poses, %s descriptors%s, %ju bytes\n", out.c_str(), file.map.size(),
              file.scan_poses.size(), storage_name(storage_of(file)), file.with_points ? ", with points" : "",
              static_cast<std::uintmax_t>(fs::file_size(out)));
}

// --- info ---

// The map holds centroids in float: their float text reads back to the stored value.
std::string point_yaml(const Eigen::Vector3d& p) {
  return "[" + number_text(float(p.x())) + ", " + number_text(float(p.y())) + ", " + number_text(float(p.z())) + "]";
}

std::string per_segment(double bytes, std::size_t segments) {
  return segments ? app::format_double(bytes / double(segments)) : "null";
}

void print_info(const fs::path& path) {
  const MapFile file = load_map_as_stored(path);
  const MapFileSummary s = summarize_map_file(file);
  const description::DescriptorSignature& d = file.descriptor;
  const std::uintmax_t bytes = fs::file_size(path);
  char model[24];
  std::snprintf(model, sizeof model, "%016llx", static_cast<unsigned long long>(d.model_hash));
  std::ostringstream y;
  y << "- file: " << app::quote_yaml(path.string()) << "\n"
    << "  file_bytes: " << bytes << "\n"
    << "  version: " << read_map_file_version(path) << "\n"
    << "  producer: " << app::quote_yaml(file.producer) << "\n"
    << "  segments: " << s.segments << "\n"
    << "  scan_poses: " << s.scan_poses << "\n"
    << "  descriptor:\n"
    << "    kind: " << app::quote_yaml(d.kind) << "\n"
    << "    parameters: " << app::quote_yaml(d.parameters) << "\n"
    << "    size: " << d.dim << "\n"
    << "    model: " << app::quote_yaml(model) << "\n";
  if (d.has_preprocessing)
    y << "    preprocessing: {grid: [" << d.preprocessing.grid_x << ", " << d.preprocessing.grid_y << ", "
      << d.preprocessing.grid_z << "], min_voxel_m: " << app::format_double(d.preprocessing.min_voxel_m)
      << ", align: " << (d.preprocessing.align ? "true" : "false") << "}\n";
  else
    y << "    preprocessing: null\n";
  y << "    storage: " << storage_name(storage_of(file)) << "\n"
    << "  points_stored: " << (file.with_points ? "true" : "false") << "\n"
    << "  stored_points: " << s.stored_points << "\n";
  if (s.centroid_box)
    y << "  centroid_box: {min: " << point_yaml(s.centroid_box->min()) << ", max: " << point_yaml(s.centroid_box->max())
      << "}\n";
  else
    y << "  centroid_box: null\n";
  if (s.time_range)
    y << "  time_range: [" << app::format_double(s.time_range->first) << ", "
      << app::format_double(s.time_range->second) << "]\n";
  else
    y << "  time_range: null\n";
  y << "  sources: {";
  for (auto it = s.sources.begin(); it != s.sources.end(); ++it)
    y << (it == s.sources.begin() ? "" : ", ") << it->first << ": " << it->second;
  y << "}\n  semantic_classes: {";
  for (auto it = s.classes.begin(); it != s.classes.end(); ++it)
    y << (it == s.classes.begin() ? "" : ", ") << app::quote_yaml(segment_class_label(it->first)) << ": "
      << it->second;
  y << "}\n"
    << "  bytes_per_segment_file: " << per_segment(double(bytes), s.segments) << "\n"
    << "  memory_bytes_per_segment: " << per_segment(double(s.memory_bytes), s.segments) << "\n";
  std::cout << y.str() << std::flush;
}

// --- merge ---

int merge(const std::vector<std::string>& arguments, const fs::path& out, const std::optional<StorageOptions>& storage,
          bool drop_points) {
  check_output(out);
  std::map<fs::path, MapFile> loaded;  // an input given twice is read once
  std::vector<MergeInput> inputs;
  MergeOptions options;
  options.drop_points = drop_points;
  options.storage = storage;
  options.producer = "segmap-map merge";
  for (const std::string& a : arguments) {
    const auto [path, placement] = parse_placed_path(a);
    auto it = loaded.find(path);
    if (it == loaded.end()) it = loaded.emplace(path, load_map_as_stored(path)).first;
    inputs.push_back({path.string(), &it->second, placement});
    options.producer += " " + path.string() + "@" + format_placement(placement);
  }
  const MapFile merged = merge_map_files(inputs, options);
  if (!drop_points && !merged.with_points)
    for (const MergeInput& in : inputs)
      if (in.file->with_points) {
        app::warn("not every input stores its segments' points: " + out.string() + " stores none");
        break;
      }
  save(out, merged);
  return 0;
}

// --- subset ---

struct SubsetOptions {
  std::string box, time;
  std::vector<int> sources;
};

SubsetFilter subset_filter(const SubsetOptions& o) {
  SubsetFilter f;
  if (!o.box.empty()) {
    const auto v = parse_number_list(o.box, 6, "--box", "xmin,ymin,zmin,xmax,ymax,zmax");
    f.box.emplace(Eigen::Vector3d(v[0], v[1], v[2]), Eigen::Vector3d(v[3], v[4], v[5]));
  }
  if (!o.time.empty()) {
    const auto v = parse_number_list(o.time, 2, "--time", "t0,t1 in seconds");
    f.time.emplace(v[0], v[1]);
  }
  for (int s : o.sources) {
    if (s < 0 || s > 65535) throw ConfigError("--source " + std::to_string(s) + ": a source is 0 to 65535");
    f.sources.push_back(static_cast<std::uint16_t>(s));
  }
  return f;
}

int subset(const fs::path& in, const fs::path& out, const SubsetOptions& o, const std::optional<StorageOptions>& storage) {
  check_output(out);
  const SubsetFilter filter = subset_filter(o);
  MapFile part = subset_map_file(load_map_as_stored(in), filter, in.string());
  if (storage) convert_storage(part, *storage);
  part.producer = "segmap-map subset " + in.string() + " (" + filter.describe() + ") of: " + part.producer;
  save(out, part);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Map files of segmap-localize --save-map: info, merge, subset, convert, export.", "segmap-map"};
  app.require_subcommand(1);
  std::vector<std::string> maps;
  std::string in, out, storage, ply, csv;
  int nlist = 0;
  bool drop_points = false, points = false;
  SubsetOptions sub;
  const std::string storage_help = "Descriptor storage of the output: f32, int8 (a quantiser fitted to all the "
                                   "descriptors) or faiss-ivf (an IVF-SQ8 index trained on all of them; builds with FAISS)";
  const std::string nlist_help = "faiss-ivf: inverted lists (default 1024; at most segments / 39 are trained)";

  auto* info = app.add_subcommand("info", "Print what each map file holds, as YAML");
  info->add_option("maps", maps, "Map files")->required();

  auto* mg = app.add_subcommand("merge", "Merge maps into one, each placed by an optional rigid transform");
  mg->add_option("maps", maps,
                 "Input map files, each FILE or FILE@x,y,z,yaw_deg (rotation by yaw about z, then the shift; applied "
                 "to its centroids, points and scan poses)")
      ->required();
  mg->add_option("--out", out, "Output map file")->required()
      ->check(segmap::app::output_check(segmap::io::OutputKind::File));
  mg->add_option("--storage", storage, storage_help + " (default: f32 when an input is f32, else the first input's)");
  mg->add_option("--nlist", nlist, nlist_help)->check(CLI::PositiveNumber);
  mg->add_flag("--drop-points", drop_points, "Do not store the segments' points (kept when every input stores them)");

  auto* sb = app.add_subcommand("subset", "Keep the segments in a box, a time interval, of some sources");
  sb->add_option("map", in, "Input map file")->required();
  sb->add_option("--out", out, "Output map file")->required()
      ->check(segmap::app::output_check(segmap::io::OutputKind::File));
  sb->add_option("--box", sub.box, "xmin,ymin,zmin,xmax,ymax,zmax: centroids inside (bounds included); also the scan "
                                   "poses kept");
  sb->add_option("--time", sub.time, "t0,t1: segments observed in [t0, t1] s");
  sb->add_option("--source", sub.sources, "Segments of this source (repeatable: any of them)");
  sb->add_option("--storage", storage, storage_help + " (default: the input's, codes as stored)");
  sb->add_option("--nlist", nlist, nlist_help)->check(CLI::PositiveNumber);

  auto* cv = app.add_subcommand("convert", "Store a map's descriptors in another storage");
  cv->add_option("map", in, "Input map file")->required();
  cv->add_option("--out", out, "Output map file")->required()
      ->check(segmap::app::output_check(segmap::io::OutputKind::File));
  cv->add_option("--storage", storage, storage_help)->required();
  cv->add_option("--nlist", nlist, nlist_help)->check(CLI::PositiveNumber);

  auto* ex = app.add_subcommand("export", "Write a map's segments as a PLY point cloud or a CSV table");
  ex->add_option("map", in, "Input map file")->required();
  auto* ply_opt = ex->add_option("--ply", ply, "PLY of the centroids (class, source, colour by class), or with --points "
                                               "of the stored points (colour by segment)")
      ->check(segmap::app::output_check(segmap::io::OutputKind::File));
  auto* csv_opt = ex->add_option("--csv", csv, "CSV, one row per segment: id,x,y,z,frame,time,class,source,num_points,"
                                               "d0..d{D-1}")
      ->check(segmap::app::output_check(segmap::io::OutputKind::File));
  ex->add_flag("--points", points, "--ply: the segments' stored points instead of their centroids")->needs(ply_opt);
  ply_opt->excludes(csv_opt);

  return app::run(app, argc, argv, [&] {
    if (info->parsed()) {
      for (const std::string& m : maps) print_info(m);
      return 0;
    }
    if (mg->parsed()) return merge(maps, out, storage_option(storage, nlist), drop_points);
    if (sb->parsed()) return subset(in, out, sub, storage_option(storage, nlist));
    if (cv->parsed()) {
      check_output(out);
      MapFile file = load_map_as_stored(in);
      convert_storage(file, *storage_option(storage, nlist));
      file.producer = "segmap-map convert " + in + " --storage " + storage + " of: " + file.producer;
      save(out, file);
      return 0;
    }
    if (ply.empty() && csv.empty()) throw ConfigError("export: give --ply FILE or --csv FILE");
    check_output(ply.empty() ? csv : ply);
    const MapFile file = load_map_as_stored(in);
    if (!csv.empty()) {
      write_segments_csv(csv, file.map);
      std::printf("wrote %s: %zu segments\n", csv.c_str(), file.map.size());
    } else if (points) {
      write_points_ply(ply, file.map, in);
      std::printf("wrote %s: the points of %zu segments\n", ply.c_str(), file.map.size());
    } else {
      write_centroids_ply(ply, file.map);
      std::printf("wrote %s: %zu segment centroids\n", ply.c_str(), file.map.size());
    }
    return 0;
  });
}
