#include "segmap/app/input_catalogue.hpp"

#include <iterator>
#include <stdexcept>

#include "segmap/app/scan_source.hpp"
#include "segmap/config/fields.hpp"
#include "segmap/dataset/segment_dataset.hpp"
#include "segmap/description/cnn_descriptor.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/io/kitti.hpp"
#include "segmap/io/point_cloud2.hpp"
#include "segmap/io/rosbag_source.hpp"
#include "segmap/io/scan_folder.hpp"
#include "segmap/io/trajectory_file.hpp"
#include "segmap/localization/map_file.hpp"

namespace segmap::policy {

namespace {
template <std::size_t N>
KindInvariants kind(const char* name, const Invariant (&list)[N]) {
  return {name, std::begin(list), std::end(list)};
}

// Markdown cell: a '|' would end the cell.
std::string cell(const std::string& s) {
  std::string out;
  for (char c : s) out += c == '|' ? std::string("\\|") : std::string(1, c);
  return out;
}
}  // namespace

const std::vector<KindInvariants>& all_invariants() {
  static const std::vector<KindInvariants> kinds = {
      kind("any input file", io::kInputFileInvariants),
      kind("KITTI sequence folder", io::kKittiSequenceInvariants),
      kind("scan (`.bin`)", io::kScanInvariants),
      kind("labels (`.label`)", io::kLabelInvariants),
      kind("poses (`poses/<seq>.txt`, `poses_file`)", io::kPosesInvariants),
      kind("times (`times.txt`)", io::kTimesInvariants),
      kind("calibration (`calib.txt`)", io::kCalibInvariants),
      kind("folder of scans (`--scans`)", io::kScanFolderInvariants),
      kind("point cloud (PCD, PLY, PointCloud2)", io::kPointCloudInvariants),
      kind("trajectory (`--trajectory`)", io::kTrajectoryInvariants),
      kind("ROS 1 bag (`--bag`)", io::kBagInvariants),
      kind("YAML config, `--set`, shorthand flags", config::kConfigInvariants),
      kind("segment dataset (HDF5)", dataset::kDatasetInvariants),
      kind("map file", localization::kMapFileInvariants),
      kind("descriptor model (TorchScript)", description::kModelInvariants),
      kind("command line", app::kCommandLineInvariants),
      kind("output path", io::kOutputInvariants),
  };
  return kinds;
}

const Invariant& invariant(const std::string& id) {
  for (const KindInvariants& k : all_invariants())
    for (const Invariant* i = k.begin; i != k.end; ++i)
      if (id == i->id) return *i;
  throw std::out_of_range("no input invariant '" + id + "'");
}

std::string policy_table_markdown() {
  std::string t = "| input | invariant | id | breach gets | message carries | checked by |\n"
                  "| --- | --- | --- | --- | --- | --- |\n";
  for (const KindInvariants& k : all_invariants())
    for (const Invariant* i = k.begin; i != k.end; ++i) {
      std::string cause = i->cause;
      std::string shown;
      for (std::size_t a = 0, b; a <= cause.size(); a = b + 1) {
        b = cause.find('|', a);
        if (b == std::string::npos) b = cause.size();
        shown += (shown.empty() ? "" : " / ") + ("\"" + cause.substr(a, b - a) + "\"");
      }
      t += "| " + std::string(i == k.begin ? k.kind : "") + " | " + cell(i->rule) + " | `" + i->id + "` | " +
           (i->treatment == Treatment::Error ? "error" : "counted, warned") + " | " + cell(shown) + " | " +
           cell(i->where) + " |\n";
    }
  return t;
}

}  // namespace segmap::policy
