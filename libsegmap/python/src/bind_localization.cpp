// The localizer, the whole system scan by scan (map-query and online, as segmap-localize runs it) and
// the LiDAR odometry.

#include <memory>

#include "common.hpp"
#include "describer_holder.hpp"
#include "segmap/localization/localizer.hpp"
#include "segmap/localization/segmap_system.hpp"
#include "segmap/odometry/lidar_odometry.hpp"

namespace segmap::python {

namespace {

using localization::LocalizationResult;
using localization::Localizer;
using localization::ScanReport;
using localization::SegMapSystem;

/// A Localizer with the describer it uses (kept alive as long as the localizer).
struct PyLocalizer {
  std::shared_ptr<DescriberHolder> describer;
  std::unique_ptr<Localizer> localizer;
};

struct PySystem {
  std::shared_ptr<DescriberHolder> describer;
  std::unique_ptr<SegMapSystem> system;
};

py::dict timings_dict(const localization::ScanTimings& t) {
  py::dict d;
  d["segmentation_ms"] = t.segmentation_ms;
  d["description_ms"] = t.description_ms;
  d["description_worker_ms"] = t.description_worker_ms;
  d["retrieval_ms"] = t.retrieval_ms;
  d["verification_ms"] = t.verification_ms;
  d["icp_ms"] = t.icp_ms;
  d["described_segments"] = t.described_segments;
  d["described_points"] = t.described_points;
  return d;
}

py::dict verification_dict(const localization::VerificationStats& s) {
  py::dict d;
  d["searches"] = s.searches;
  d["budget_hits"] = s.budget_hits;
  d["max_nodes"] = s.max_nodes;
  return d;
}

const char* role_name(localization::ScanRole r) {
  switch (r) {
    case localization::ScanRole::kMap: return "map";
    case localization::ScanRole::kQuery: return "query";
    case localization::ScanRole::kOnline: return "online";
  }
  return "?";
}

}  // namespace

void bind_localization(py::module_& m) {
  py::class_<LocalizationResult>(m, "LocalizationResult", "One localization attempt against a segment map.")
      .def_readonly("attempted", &LocalizationResult::attempted)
      .def_readonly("accepted", &LocalizationResult::accepted)
      .def_property_readonly("T_map_local", [](const LocalizationResult& r) { return from_pose(r.T_map_local); },
                             "Map frame <- the drive's odometry frame, (4, 4).")
      .def_readonly("local_segments", &LocalizationResult::local_segments)
      .def_readonly("candidates", &LocalizationResult::candidates)
      .def_readonly("inliers", &LocalizationResult::inliers)
      .def_readonly("edges", &LocalizationResult::edges)
      .def_readonly("clique_size", &LocalizationResult::clique_size)
      .def_readonly("rms_m", &LocalizationResult::rms_m)
      .def_readonly("matches", &LocalizationResult::matches, "(local segment id, map segment id) of the inliers.")
      .def_readonly("map_anchor_frame", &LocalizationResult::map_anchor_frame)
      .def_readonly("icp_refined", &LocalizationResult::icp_refined)
      .def("__repr__", [](const LocalizationResult& r) {
        return std::string("segmap.LocalizationResult(accepted=") + (r.accepted ? "True" : "False") +
               ", inliers=" + std::to_string(r.inliers) + ")";
      });

  py::class_<localization::DescribedSegment>(m, "DescribedSegment", "A completed segment, described, ready for a map.")
      .def_property_readonly("id", [](const localization::DescribedSegment& s) { return s.segment.id; })
      .def_property_readonly("centroid", [](const localization::DescribedSegment& s) { return from_vector3(s.segment.centroid); })
      .def_property_readonly("frame", [](const localization::DescribedSegment& s) { return s.segment.frame; })
      .def_property_readonly("time", [](const localization::DescribedSegment& s) { return s.segment.time; })
      .def_property_readonly("semantic_class", [](const localization::DescribedSegment& s) { return s.segment.semantic_class; })
      .def_property_readonly("num_points", [](const localization::DescribedSegment& s) { return s.segment.num_points; })
      .def_property_readonly("descriptor", [](const localization::DescribedSegment& s) {
        return owning_array(std::vector<float>(s.descriptor.data(), s.descriptor.data() + s.descriptor.size()),
                            {s.descriptor.size()});
      });

  py::class_<PyLocalizer>(
      m, "Localizer",
      "Segments and describes a drive scan by scan and localizes its local segments against a SegmentMap.")
      .def(py::init([](const localization::LocalizerConfig& config, const segmentation::SegmentationPipelineConfig& seg,
                       std::shared_ptr<DescriberHolder> describer, std::uint16_t source, bool keep_points) {
             auto loc = std::make_unique<Localizer>(config, seg, describer->get(), source, keep_points);
             return PyLocalizer{std::move(describer), std::move(loc)};
           }),
           py::arg("config"), py::arg("segmentation"), py::arg("describer"), py::arg("source") = 0,
           py::arg("keep_points") = false)
      .def(
          "process",
          [](PyLocalizer& l, const py::handle& points, const py::handle& pose, double time, std::size_t frame,
             const py::handle& labels) {
            const PointCloud cloud = to_point_cloud(points, "points");
            const std::vector<PointLabel> lab = to_labels(labels, "labels", cloud.size());
            const Pose T = to_pose(pose, "pose");
            py::gil_scoped_release release;
            return l.localizer->process(cloud, lab, T, time, frame);
          },
          py::arg("points"), py::arg("pose"), py::arg("time"), py::arg("frame"), py::arg("labels") = py::none(),
          "Segments and describes one scan (sensor-frame points, odometry pose (4, 4)).")
      .def(
          "localize",
          [](PyLocalizer& l, const recognition::SegmentMap& map, double query_time, bool time_filter) {
            py::gil_scoped_release release;
            return l.localizer->localize(map, query_time, time_filter);
          },
          py::arg("map"), py::arg("query_time") = 0.0, py::arg("time_filter") = false,
          "Localizes the current local segments against map (time_filter: skip map segments observed within "
          "config.time_filter_s before query_time, for loop closure on one's own map).")
      .def("take_completed", [](PyLocalizer& l) { return l.localizer->take_completed(); },
           py::call_guard<py::gil_scoped_release>(), "Completed tracks since the last call, described.")
      .def("flush", [](PyLocalizer& l) { l.localizer->flush(); }, py::call_guard<py::gil_scoped_release>(),
           "Completes every open track (take_completed then hands them out).")
      .def_property_readonly("num_local_segments", [](const PyLocalizer& l) { return l.localizer->num_local_segments(); })
      .def_property_readonly("timings", [](const PyLocalizer& l) { return timings_dict(l.localizer->timings()); })
      .def_property_readonly("describer", [](const PyLocalizer& l) { return l.describer; });

  py::class_<ScanReport>(m, "ScanReport", "What System.process did with one scan.")
      .def_readonly("index", &ScanReport::index)
      .def_readonly("frame", &ScanReport::frame)
      .def_property_readonly("role", [](const ScanReport& r) { return std::string(role_name(r.role)); },
                             "'map', 'query' (map-query mode) or 'online'.")
      .def_readonly("localization", &ScanReport::localization)
      .def_readonly("localized", &ScanReport::localized, "Accepted at localizer.verification.min_consistent.")
      .def_readonly("empty_scan", &ScanReport::empty_scan, "The scan had no points: never localized.")
      .def_property_readonly("T_world_sensor", [](const ScanReport& r) { return from_pose(r.T_world_sensor); },
                             "query: the estimate when the localizer accepted, else the odometry; online: the pose "
                             "graph's estimate; map scans: the map pose.")
      .def_readonly("node", &ScanReport::node)
      .def_property_readonly("closure", [](const ScanReport& r) {
        py::dict d;
        d["added"] = r.closure.added;
        d["gated"] = r.closure.gated;
        d["anchor_node"] = r.closure.anchor_node;
        d["anchor_frame"] = r.anchor_frame;
        d["T_anchor_node"] = from_pose(r.closure.T_anchor_node);
        d["optimized"] = r.closure.optimized;
        return d;
      }, "online: the loop closure of this scan, if any (added, gated, anchor node and frame, measurement).")
      .def_readonly("segments_inserted", &ScanReport::segments_inserted)
      .def_readonly("segments_moved", &ScanReport::segments_moved)
      .def_readonly("has_error", &ScanReport::has_error, "With a true pose: error_m and rotation_error_deg are set.")
      .def_readonly("error_m", &ScanReport::error_m)
      .def_readonly("rotation_error_deg", &ScanReport::rotation_error_deg)
      .def_property_readonly("timings", [](const ScanReport& r) {
        py::dict d = timings_dict(r.timings);
        d["map_update_ms"] = r.map_update_ms;
        d["pose_graph_ms"] = r.pose_graph_ms;
        return d;
      })
      .def_property_readonly("total_ms", &ScanReport::total_ms)
      .def("__repr__", [](const ScanReport& r) {
        return "segmap.ScanReport(frame=" + std::to_string(r.frame) + ", role=" + role_name(r.role) +
               ", localized=" + (r.localized ? "True" : "False") + ")";
      });

  py::class_<PySystem>(
      m, "System",
      "SegMap as segmap-localize runs it, scan by scan. map-query mode: the first config.map_scans scans build the "
      "map (pass their true poses), the others are queries (pass the drive's odometry and, to score them, the true "
      "pose). online mode: loop closure with pose-graph correction (pass the odometry).")
      .def(py::init([](const localization::SegMapSystemConfig& config, std::shared_ptr<DescriberHolder> describer,
                       int evaluate_down_to, const py::object& prior) {
             std::optional<recognition::SegmentMap> start;
             if (!prior.is_none()) start.emplace(std::move(prior.cast<recognition::SegmentMap&>()));
             auto sys = std::make_unique<SegMapSystem>(config, describer->get(), evaluate_down_to, std::move(start));
             return PySystem{std::move(describer), std::move(sys)};
           }),
           py::arg("config"), py::arg("describer"), py::arg("evaluate_down_to") = 0, py::arg("prior") = py::none(),
           "evaluate_down_to (map-query): verify queries down to this many consistent correspondences so that their "
           "estimates can be scored below the threshold (ScanReport.localized stays at the threshold). prior "
           "(map-query): start from this map (a loaded map file's; it is moved into the system and left empty; then "
           "map_scans is usually 0).")
      .def(
          "process",
          [](PySystem& s, const py::handle& points, const py::handle& pose, double time, std::optional<std::size_t> frame,
             const py::handle& labels, const py::handle& true_pose) {
            const PointCloud cloud = to_point_cloud(points, "points");
            const std::vector<PointLabel> lab = to_labels(labels, "labels", cloud.size());
            localization::ScanInput in;
            in.points = &cloud;
            in.labels = &lab;
            in.T_odom_sensor = to_pose(pose, "pose");
            in.time = time;
            in.frame = frame.value_or(s.system->scans());
            if (!true_pose.is_none()) in.T_true = to_pose(true_pose, "true_pose");
            py::gil_scoped_release release;
            return s.system->process(in);
          },
          py::arg("points"), py::arg("pose"), py::arg("time") = 0.0, py::arg("frame") = py::none(),
          py::arg("labels") = py::none(), py::arg("true_pose") = py::none(),
          "One scan: points (N, 4) float32 in the sensor frame, pose (4, 4) (map scans: the map pose; queries and "
          "online: the odometry), true_pose (4, 4) or None (only for the report's errors).")
      .def("finish_map", [](PySystem& s) { s.system->finish_map(); }, py::call_guard<py::gil_scoped_release>(),
           "map-query: completes the map (called by the first query if not before).")
      .def("finish", [](PySystem& s) { s.system->finish(); }, py::call_guard<py::gil_scoped_release>(),
           "End of the drive: online, optimises and corrects the map; map-query, finish_map().")
      .def_property_readonly("map", [](const PySystem& s) -> const recognition::SegmentMap& { return s.system->map(); },
                             py::return_value_policy::reference_internal,
                             "The system's segment map (read it; the system changes it as scans arrive).")
      .def_property_readonly("poses", [](const PySystem& s) { return from_poses(s.system->poses()); },
                             "online: the pose graph's estimate of every scan processed, (N, 4, 4).")
      .def_property_readonly("odometry", [](const PySystem& s) { return from_poses(s.system->odometry()); })
      .def_property_readonly("scans", [](const PySystem& s) { return s.system->scans(); })
      .def_property_readonly("online", [](const PySystem& s) { return s.system->online(); })
      .def_property_readonly("rejected_vehicles", [](const PySystem& s) { return s.system->rejected_vehicles(); })
      .def_property_readonly("verification_stats", [](const PySystem& s) { return verification_dict(s.system->verification_stats()); })
      .def_property_readonly("config", [](const PySystem& s) { return s.system->config(); })
      .def_property_readonly("describer", [](const PySystem& s) { return s.describer; });
}

void bind_odometry(py::module_& m) {
  py::class_<odometry::OdometryResult>(m, "OdometryResult", "One scan's registration.")
      .def_property_readonly("pose", [](const odometry::OdometryResult& r) { return from_pose(r.pose); },
                             "T_world_sensor at the scan's middle instant, (4, 4).")
      .def_property_readonly("status", [](const odometry::OdometryResult& r) { return std::string(odometry::odometry_status_name(r.status)); },
                             "registered, too-few-points, not-converged, degenerate or first.")
      .def_readonly("iterations", &odometry::OdometryResult::iterations)
      .def_readonly("input_points", &odometry::OdometryResult::input_points)
      .def_readonly("source_points", &odometry::OdometryResult::source_points)
      .def_readonly("correspondences", &odometry::OdometryResult::correspondences)
      .def_readonly("threshold_m", &odometry::OdometryResult::threshold_m)
      .def_readonly("condition", &odometry::OdometryResult::condition)
      .def_readonly("degenerate_directions", &odometry::OdometryResult::degenerate_directions)
      .def_property_readonly("total_ms", &odometry::OdometryResult::total_ms);

  py::class_<odometry::LidarOdometry>(m, "LidarOdometry",
                                      "LiDAR odometry (what segmap-odometry runs): register each scan against a local map.")
      .def(py::init([](const odometry::LidarOdometryConfig& config, const py::handle& initial_pose) {
             return odometry::LidarOdometry(config, initial_pose.is_none() ? Pose::Identity() : to_pose(initial_pose, "initial_pose"));
           }),
           py::arg("config") = odometry::LidarOdometryConfig{}, py::arg("initial_pose") = py::none())
      .def(
          "process",
          [](odometry::LidarOdometry& o, const py::handle& points, double time, const py::handle& point_times) {
            const PointCloud cloud = to_point_cloud(points, "points");
            std::vector<float> times;
            if (!point_times.is_none()) {
              const auto a = checked_array<float>(point_times, "point_times", {static_cast<py::ssize_t>(cloud.size())},
                                                  "a (N,) float32 array of revolution fractions, one per point");
              times.assign(a.data(), a.data() + a.shape(0));
            }
            py::gil_scoped_release release;
            return o.process(cloud, time, point_times.is_none() ? nullptr : &times);
          },
          py::arg("points"), py::arg("time"), py::arg("point_times") = py::none(),
          "Registers the next scan taken at time [s] (increasing). point_times: each point's revolution fraction "
          "(None: from its azimuth).")
      .def_property_readonly("poses", [](const odometry::LidarOdometry& o) { return from_poses(o.poses()); })
      .def_property_readonly("stats", [](const odometry::LidarOdometry& o) {
        const auto& s = o.stats();
        py::dict d;
        d["scans"] = s.scans;
        d["registered"] = s.registered;
        d["too_few_points"] = s.too_few_points;
        d["not_converged"] = s.not_converged;
        d["degenerate"] = s.degenerate;
        d["iterations"] = s.iterations;
        d["deskew_retries"] = s.deskew_retries;
        d["min_condition"] = s.min_condition;
        return d;
      })
      .def_property_readonly("config", &odometry::LidarOdometry::config);
}

}  // namespace segmap::python
