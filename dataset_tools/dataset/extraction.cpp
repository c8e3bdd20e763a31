#include "extraction.hpp"

#include <algorithm>
#include <map>

#include "segmap/common/error.hpp"
#include "segmap/io/semantic_classes.hpp"

namespace segmap::tools {

dataset::SegmentObservation to_dataset_observation(const segmentation::Observation& o, std::uint32_t track) {
  dataset::SegmentObservation d;
  d.track = track;
  d.scan = static_cast<std::uint32_t>(o.frame);
  d.time = o.time;
  d.robot_pose = o.robot_pose;
  d.centroid = o.centroid;
  d.T_world_local = Pose::Identity();
  d.T_world_local.translation() = o.centroid;
  d.points.reserve(o.points.size());
  const Eigen::Vector3f c = o.centroid.cast<float>();
  for (const auto& p : o.points) d.points.push_back(p - c);
  if (!o.labels.empty()) {
    std::map<std::uint32_t, std::size_t> inst;  // (semantic, instance): instance ids are per class
    for (const auto& l : o.labels) ++inst[l.encode()];
    d.semantic = static_cast<std::uint16_t>(majority_semantic_id(o.labels));
    d.instance = PointLabel::decode(
                     std::max_element(inst.begin(), inst.end(), [](auto& a, auto& b) { return a.second < b.second; })->first)
                     .instance;
    d.segment_class = segment_class_of(d.semantic);
  }
  return d;
}

dataset::SegmentDataset extract_sequence(const io::KittiSequence& seq, const std::string& source,
                                         const ExtractionConfig& config, const ExtractionProgress& progress) {
  if (!seq.has_poses())
    throw InputError(seq.poses_path().string() +
                     ": not found; extraction needs ground-truth poses (or --set a poses file)");
  std::vector<std::size_t> frames;
  for (std::size_t i = 0; i < seq.frames().size(); ++i) {
    const std::size_t f = seq.frames()[i];
    if (f < static_cast<std::size_t>(config.first_frame)) continue;
    frames.push_back(f);
  }
  std::vector<std::size_t> used;
  for (std::size_t i = 0; i < frames.size(); i += static_cast<std::size_t>(config.frame_step)) used.push_back(frames[i]);
  if (config.max_frames > 0 && used.size() > static_cast<std::size_t>(config.max_frames))
    used.resize(static_cast<std::size_t>(config.max_frames));
  if (used.empty()) throw InputError(seq.sequence_dir().string() + ": no scans to extract (check first_frame)");

  dataset::SegmentDataset out;
  out.sequences.push_back({seq.sequence(), source});
  segmentation::SegmentationPipeline pipe(config.segmentation);
  auto add_tracks = [&](const std::vector<segmentation::Track>& tracks) {
    for (const auto& t : tracks)
      for (const auto& o : t.observations) out.observations.push_back(to_dataset_observation(o, t.id));
  };
  for (std::size_t i = 0; i < used.size(); ++i) {
    const std::size_t f = used[i];
    // In the frame of its pose (de-skewed with the motion of the poses when the scans need it).
    const io::Scan scan = seq.read_scan_deskewed(f);
    const auto& r = pipe.process(scan.points, scan.labels, seq.pose_velo(f), seq.time(f), f);
    for (const auto& m : r.merges)
      out.merges.push_back({0, static_cast<std::uint32_t>(m.frame), m.from, m.into});
    add_tracks(r.completed);
    if (progress) progress(i + 1, used.size());
  }
  add_tracks(pipe.flush());
  // Deterministic order: by track, then scan.
  std::stable_sort(out.observations.begin(), out.observations.end(), [](const auto& a, const auto& b) {
    return std::tie(a.track, a.scan) < std::tie(b.track, b.scan);
  });
  return out;
}

io::KittiReaderConfig reader_config(const ExtractionConfig& config) {
  io::KittiReaderConfig rc;
  rc.motion_compensated = config.motion_compensated;
  return rc;
}

std::vector<CandidatePair> add_ground_truth(dataset::SegmentDataset& data, const ExtractionConfig& config) {
  auto pairs = candidate_pairs(data, config.correspondences);
  select_correspondences(data, pairs, config.correspondences, config.classes);
  assign_classes(data, config.classes);
  return pairs;
}

}  // namespace segmap::tools
