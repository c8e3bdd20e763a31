#pragma once
// Extraction: run the segmentation pipeline over a posed KITTI-format sequence and record
// every segment track with all its observations (the raw material of a segment dataset).

#include <functional>
#include <string>

#include "ground_truth.hpp"
#include "segmap/dataset/segment_dataset.hpp"
#include "segmap/io/kitti.hpp"
#include "segmap/segmentation/pipeline.hpp"

namespace segmap::tools {

struct ExtractionConfig {
  segmentation::SegmentationPipelineConfig segmentation;
  CorrespondenceConfig correspondences;
  ClassConfig classes;
  std::int64_t first_frame = 0;  // frames before this are skipped
  std::int64_t max_frames = 0;   // 0: all frames from first_frame on
  std::int64_t frame_step = 1;   // use every n-th scan
  std::string motion_compensated = io::KittiReaderConfig{}.motion_compensated;

  template <class V>
  void visit(V& v) {
    v.section("segmentation", segmentation, "The segmentation pipeline (as for segmap-segment).");
    v.section("correspondences", correspondences, "Ground-truth correspondences between visits.");
    v.section("classes", classes, "Training classes and the train/validation split.");
    v.field("first_frame", first_frame, "Skip the scans before this frame index.", {0.0, 1e9});
    v.field("max_frames", max_frames, "Use at most this many scans per sequence (0: all).", {0.0, 1e9});
    v.field("frame_step", frame_step, "Use every n-th scan.", {1.0, 1000.0});
    v.choice("motion_compensated", motion_compensated, {"auto", "yes", "no"},
             "Whether the scans are already motion-compensated (the KITTI reader's motion_compensated). auto: a "
             "segmap-simulate sequence whose run stamp says sensor.motion_distortion: true is not, and its scans "
             "are de-skewed with the motion of the poses before they are segmented; real KITTI's are. yes: never "
             "de-skew; no: always.");
  }
};

/// Called after each scan with (scans done, scans in total).
using ExtractionProgress = std::function<void(std::size_t, std::size_t)>;

/// Observations and merge events of one sequence (no ground truth yet: see ground_truth.hpp).
/// The returned dataset holds one sequence (index 0). Scans are de-skewed with the motion of the
/// sequence's poses when it needs it (KittiSequence::needs_deskew; open it with reader_config(config)).
/// Throws InputError when the sequence has no poses.
dataset::SegmentDataset extract_sequence(const io::KittiSequence& seq, const std::string& source,
                                         const ExtractionConfig& config, const ExtractionProgress& progress = {});

/// The KITTI reader's options for extraction with `config` (its motion_compensated).
io::KittiReaderConfig reader_config(const ExtractionConfig& config);

/// Adds ground truth (candidate pairs, correspondences, classes, splits) to merged sequences;
/// returns the candidate pairs (for the quality report).
std::vector<CandidatePair> add_ground_truth(dataset::SegmentDataset& data, const ExtractionConfig& config);

/// Observation of a segment track in the dataset's terms: points relative to the centroid,
/// majority semantic and instance of the voxel labels.
dataset::SegmentObservation to_dataset_observation(const segmentation::Observation& o, std::uint32_t track);

}  // namespace segmap::tools
