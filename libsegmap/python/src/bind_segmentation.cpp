// The segmentation pipeline scan by scan, its segments and their tracks.

#include <map>

#include "common.hpp"
#include "segmap/io/semantic_classes.hpp"
#include "segmap/segmentation/pipeline.hpp"

namespace segmap::python {

namespace {

using segmentation::Observation;
using segmentation::ScanResult;
using segmentation::SegmentationPipeline;
using segmentation::SegmentationPipelineConfig;
using segmentation::SegmentSnapshot;
using segmentation::Track;

/// The most frequent semantic id among `labels` (the smallest on a tie), or -1 without labels.
int class_of(const std::vector<PointLabel>& labels) {
  const int id = majority_semantic_id(labels);
  return id < 0 ? -1 : static_cast<int>(segment_class_of(static_cast<std::uint16_t>(id)));
}

template <class T>
void def_points_and_labels(py::class_<T>& c) {
  c.def_property_readonly(
       "points", [](py::object self) { return view_points3(self.cast<const T&>().points, self); },
       "(N, 3) float32 world-frame points, one per active voxel (a read-only view).")
      .def_property_readonly(
          "labels", [](const T& s) { return from_labels(s.labels); },
          "(N,) uint32 majority label of each voxel; empty when no labels were given.")
      .def_property_readonly(
          "semantic_id", [](const T& s) { return majority_semantic_id(s.labels); },
          "The most frequent SemanticKITTI id of its voxels (-1 without labels).")
      .def_property_readonly(
          "semantic_class", [](const T& s) { return class_of(s.labels); },
          "The paper's class of semantic_id: 0 other, 1 vehicle, 2 building, -1 without labels.");
}

}  // namespace

void bind_segmentation(py::module_& m) {
  py::class_<SegmentSnapshot> snap(m, "Segment", "A reportable segment of the local map as it is now.");
  snap.def_readonly("id", &SegmentSnapshot::id)
      .def_property_readonly("centroid", [](const SegmentSnapshot& s) { return from_vector3(s.centroid); })
      .def("__len__", [](const SegmentSnapshot& s) { return s.points.size(); })
      .def("__repr__", [](const SegmentSnapshot& s) {
        return "segmap.Segment(id=" + std::to_string(s.id) + ", points=" + std::to_string(s.points.size()) + ")";
      });
  def_points_and_labels(snap);

  py::class_<Observation> obs(m, "Observation", "A segment as it was after one scan (one element of a track).");
  obs.def_readonly("frame", &Observation::frame)
      .def_readonly("scan_index", &Observation::scan_index)
      .def_readonly("time", &Observation::time)
      .def_property_readonly("robot_pose", [](const Observation& o) { return from_pose(o.robot_pose); },
                             "T_world_velodyne of that scan, (4, 4).")
      .def_property_readonly("centroid", [](const Observation& o) { return from_vector3(o.centroid); });
  def_points_and_labels(obs);

  py::class_<Track>(m, "Track", "The history s_1..s_n of one segment as it grew.")
      .def_readonly("id", &Track::id)
      .def_readonly("observations", &Track::observations)
      .def_property_readonly("end", [](const Track& t) { return std::string(segmentation::track_end_name(t.end)); },
                             "Why it ended: left-map, merged, flushed or stopped-growing.")
      .def_readonly("merged_into", &Track::merged_into)
      .def_readonly("completed_frame", &Track::completed_frame)
      .def_readonly("final_size", &Track::final_size)
      .def_readonly("exceeded_max_size", &Track::exceeded_max_size)
      .def("__repr__", [](const Track& t) {
        return "segmap.Track(id=" + std::to_string(t.id) + ", observations=" + std::to_string(t.observations.size()) +
               ", end=" + segmentation::track_end_name(t.end) + ")";
      });

  py::class_<ScanResult>(m, "ScanResult", "What one scan did to the segmentation.")
      .def_readonly("frame", &ScanResult::frame)
      .def_readonly("input_points", &ScanResult::input_points)
      .def_readonly("ground_points", &ScanResult::ground_points)
      .def_readonly("inserted_points", &ScanResult::inserted_points)
      .def_readonly("num_voxels", &ScanResult::num_voxels)
      .def_readonly("num_segments", &ScanResult::num_segments)
      .def_readonly("num_reportable_segments", &ScanResult::num_reportable_segments)
      .def_readonly("new_observations", &ScanResult::new_observations)
      .def_property_readonly(
          "merges",
          [](const ScanResult& r) {
            std::vector<std::pair<std::uint32_t, std::uint32_t>> out;
            for (const auto& e : r.merges) out.emplace_back(e.from, e.into);
            return out;
          },
          "(from, into) segment ids merged in this scan.")
      .def_readonly("completed", &ScanResult::completed, "Tracks completed in this scan.")
      .def_property_readonly(
          "ground_mask",
          [](const ScanResult& r) {
            py::array_t<bool> a(static_cast<py::ssize_t>(r.ground_mask.size()));
            for (std::size_t i = 0; i < r.ground_mask.size(); ++i) a.mutable_at(static_cast<py::ssize_t>(i)) = r.ground_mask[i] != 0;
            return a;
          },
          "(N,) bool, True for the input points taken as ground.")
      .def_property_readonly("total_ms", &ScanResult::total_ms);

  py::class_<SegmentationPipeline>(
      m, "SegmentationPipeline",
      "Incremental segmentation (what segmap-segment runs): feed scans in order with their poses; read the "
      "segments of the local map and the tracks that complete.")
      .def(py::init<const SegmentationPipelineConfig&>(), py::arg("config") = SegmentationPipelineConfig{})
      .def(
          "process",
          [](SegmentationPipeline& p, const py::handle& points, const py::handle& pose, double time,
             std::optional<std::size_t> frame, const py::handle& labels) {
            const PointCloud cloud = to_point_cloud(points, "points");
            const std::vector<PointLabel> l = to_labels(labels, "labels", cloud.size());
            const Pose T = to_pose(pose, "pose");
            py::gil_scoped_release release;
            return p.process(cloud, l, T, time, frame.value_or(p.scans_processed()));
          },
          py::arg("points"), py::arg("pose"), py::arg("time") = 0.0, py::arg("frame") = py::none(),
          py::arg("labels") = py::none(),
          "One scan: points (N, 4) or (N, 3) float32 in the sensor frame, pose the sensor's (4, 4) in the world, "
          "labels (N,) uint32 or None. frame defaults to the number of scans processed.")
      .def("segments", &SegmentationPipeline::segments, py::call_guard<py::gil_scoped_release>(),
           "The reportable segments now (size within the track limits), ascending id.")
      .def(
          "track", [](const SegmentationPipeline& p, std::uint32_t id) -> std::optional<Track> {
            const Track* t = p.open_track(id);
            return t ? std::optional<Track>(*t) : std::nullopt;
          },
          py::arg("segment_id"), "The open track of a segment (its observations so far), or None.")
      .def("flush", &SegmentationPipeline::flush, py::call_guard<py::gil_scoped_release>(),
           "Completes every remaining track (end 'flushed') and empties the map.")
      .def_property_readonly("scans_processed", &SegmentationPipeline::scans_processed)
      .def_property_readonly("num_open_tracks", &SegmentationPipeline::num_open_tracks)
      .def_property_readonly("config", &SegmentationPipeline::config);
}

}  // namespace segmap::python
