#pragma once
// The training/evaluation dataset: every observation of every segment track, with the
// ground truth of which segments are the same piece of the world. Written by
// segmap-dataset (dataset_tools/), read by the trainer, the evaluator and h5py.
// The HDF5 layout is documented in docs/dataset-format.md.

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "segmap/common/input_policy.hpp"
#include "segmap/common/types.hpp"
#include "segmap/io/semantic_classes.hpp"

namespace segmap::dataset {

/// What a segment dataset (HDF5) must satisfy, checked by dataset::read_hdf5 before HDF5 parses it and then table by table (policy::Invariant).
inline constexpr policy::Invariant kDatasetInvariants[] = {
    {"dataset.signature", "it is a segmap dataset: segmap's checksum block and an HDF5 signature", policy::Treatment::Error, "not a segmap dataset|without segmap's checksum block", "dataset::read_hdf5"},
    {"dataset.checksum", "its bytes match the checksum block (not truncated, extended or changed since written; `segmap-dataset seal` for trusted files)", policy::Treatment::Error, "truncated or extended dataset|checksum|corrupt dataset", "dataset::read_hdf5"},
    {"dataset.schema", "its schema version is this build's and every table is there with its rows", policy::Treatment::Error, "schema version|missing|rows, expected|has rank|not a readable segmap HDF5 dataset", "dataset::read_hdf5"},
    {"dataset.references", "offsets are sorted and match the points; observations name existing sequences, classes and splits; correspondences existing observations", policy::Treatment::Error, "names a missing|out-of-range|is out of range|is not sorted|does not match", "dataset::read_hdf5"},
    {"dataset.merge_distinct", "the files of a `segmap-dataset merge` are distinct", policy::Treatment::Error, "is given twice", "segmap-dataset merge"},
    {"dataset.finite", "centroids are finite (points: `segmap-train` refuses the dataset naming the observation)", policy::Treatment::Error, "is not finite|non-finite", "dataset::read_hdf5, trainer::train"},
};

/// Version of the HDF5 layout; readers refuse other versions.
constexpr int kSchemaVersion = 1;

enum class Split : std::uint8_t { kTrain = 0, kValidation = 1 };

/// One observation s_i of a segment track: the segment as it was after some scan.
struct SegmentObservation {
  std::uint32_t sequence = 0;  ///< index into SegmentDataset::sequences
  std::uint32_t track = 0;     ///< segment track id, unique within its sequence
  std::uint32_t scan = 0;      ///< frame index of the scan after which it was observed
  double time = 0.0;           ///< seconds (times.txt of the sequence)
  Pose robot_pose = Pose::Identity();     ///< T_w_velo of that scan
  Pose T_world_local = Pose::Identity();  ///< points_world = T_world_local * points
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  ///< world frame
  std::vector<Eigen::Vector3f> points;                 ///< local frame
  std::uint16_t semantic = 0;  ///< majority SemanticKITTI id (0 when unlabeled)
  std::uint16_t instance = 0;  ///< majority instance id (0 when unlabeled)
  SegmentClass segment_class = SegmentClass::kOther;
  std::int32_t class_id = -1;  ///< training class; -1 when filtered out
  Split split = Split::kTrain;

  /// Points in the world frame.
  std::vector<Eigen::Vector3f> world_points() const;
};

/// Two complete observations of the same piece of the world, from different visits.
struct Correspondence {
  std::uint32_t a = 0, b = 0;  ///< observation indices
  double jaccard = 0.0;        ///< Jaccard index of the two 3D convex hulls
  double centroid_distance = 0.0;
  Split split = Split::kTrain;
};

/// Track `from` was merged into track `into` after scan `scan`.
struct MergeEvent {
  std::uint32_t sequence = 0, scan = 0, from = 0, into = 0;
};

struct SequenceInfo {
  std::string name;    ///< e.g. "00"
  std::string source;  ///< the KITTI folder it was extracted from
};

struct SegmentDataset {
  std::vector<SequenceInfo> sequences;
  std::vector<SegmentObservation> observations;
  std::vector<Correspondence> correspondences;
  std::vector<MergeEvent> merges;
  std::int32_t num_classes = 0;  ///< class_id values are 0..num_classes-1
  std::string config_yaml;       ///< the extraction config, for provenance

  /// Index of the last (most complete) observation of each track, keyed by (sequence, track).
  std::vector<std::uint32_t> last_observation_of_each() const;
};

/// Writes atomically (temporary file, then rename). Throws OutputError.
void write_hdf5(const std::filesystem::path& path, const SegmentDataset& data);
/// Throws InputError naming the file on a missing, corrupt or truncated file or a wrong schema version.
/// The file's checksum block (its HDF5 user block, docs/dataset-format.md) is checked first: HDF5 itself
/// is never handed a file that changed after it was written.
SegmentDataset read_hdf5(const std::filesystem::path& path);
/// Gives a dataset a checksum block that matches its bytes: a file without room for one (another writer,
/// or segmap before the block) is rewritten atomically, a file with room gets its block (re)written in
/// place. Trusts the file (HDF5 reads it unchecked): for files you know to be good.
void seal_hdf5(const std::filesystem::path& path);

}  // namespace segmap::dataset
