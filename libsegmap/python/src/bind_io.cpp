// Readers: a drive from any source the programs read (KITTI folder, scan folder, bag) as a Sequence of
// Scans whose arrays view the scan's buffers; the single-file readers; the KITTI writer.

#include "common.hpp"
#include "segmap/app/scan_source.hpp"
#include "segmap/io/kitti.hpp"
#include "segmap/io/point_cloud_file.hpp"
#include "segmap/io/semantic_classes.hpp"

namespace segmap::python {

namespace {

static_assert(sizeof(PointLabel) == 4, "a PointLabel is its uint32 encoding");

py::dict problems_dict(const io::ScanProblems& p) {
  py::dict d;
  d["empty_files"] = p.empty_files;
  d["all_nonfinite_scans"] = p.all_nonfinite;
  d["scans_with_nonfinite"] = p.scans_with_nonfinite;
  d["nonfinite_points"] = p.nonfinite_points;
  d["scans_with_far_returns"] = p.scans_with_far;
  d["far_returns"] = p.far_points;
  d["warnings"] = p.messages();
  return d;
}

}  // namespace

void bind_io(py::module_& m) {
  py::class_<io::Scan>(m, "Scan", "One scan as read: its returns in the sensor frame, labels and per-point times.")
      .def_readonly("frame", &io::Scan::frame)
      .def_property_readonly(
          "points",
          [](py::object self) {
            const auto& s = self.cast<const io::Scan&>();
            return view(reinterpret_cast<const float*>(s.points.data()),
                        {static_cast<py::ssize_t>(s.points.size()), 4}, self);
          },
          "(N, 4) float32 x, y, z, intensity in the sensor frame (a read-only view; non-finite returns dropped).")
      .def_property_readonly(
          "labels",
          [](py::object self) {
            const auto& s = self.cast<const io::Scan&>();
            return view(reinterpret_cast<const std::uint32_t*>(s.labels.data()),
                        {static_cast<py::ssize_t>(s.labels.size())}, self);
          },
          "(N,) uint32 SemanticKITTI labels (semantic id in the low 16 bits), empty without a label file.")
      .def_property_readonly(
          "point_times",
          [](py::object self) {
            const auto& s = self.cast<const io::Scan&>();
            return view(s.point_times.data(), {static_cast<py::ssize_t>(s.point_times.size())}, self);
          },
          "(N,) float32 per-point times [s] relative to the scan's time, empty when the source has none.")
      .def_readonly("records_in_file", &io::Scan::records_in_file)
      .def_readonly("dropped_nonfinite", &io::Scan::dropped_nonfinite)
      .def_readonly("dropped_far", &io::Scan::dropped_far)
      .def("__len__", [](const io::Scan& s) { return s.points.size(); })
      .def("__repr__", [](const io::Scan& s) {
        return "segmap.Scan(frame=" + std::to_string(s.frame) + ", points=" + std::to_string(s.points.size()) + ")";
      });

  py::class_<io::KittiSequence>(
      m, "Sequence",
      "A drive: its scans, poses (the velodyne's in the world, p_w = T p_velo), times, labels and calibration. "
      "Open one with segmap.open_kitti or segmap.open_sequence; every file is checked when it is opened "
      "(segmap.InputError naming the file and the problem).")
      .def_property_readonly("name", &io::KittiSequence::sequence, "The sequence id (KITTI) or the source's name.")
      .def_property_readonly("directory", [](const io::KittiSequence& s) { return s.sequence_dir().string(); })
      .def_property_readonly(
          "frames",
          [](const io::KittiSequence& s) {
            std::vector<std::uint64_t> f(s.frames().begin(), s.frames().end());
            return owning_array(std::move(f), {static_cast<py::ssize_t>(s.frames().size())});
          },
          "(F,) uint64 frame indices of the scans present, ascending.")
      .def("__len__", [](const io::KittiSequence& s) { return s.frames().size(); })
      .def_property_readonly("has_poses", &io::KittiSequence::has_poses)
      .def_property_readonly("has_times", &io::KittiSequence::has_times)
      .def_property_readonly("has_labels", &io::KittiSequence::has_labels)
      .def_property_readonly("needs_deskew", &io::KittiSequence::needs_deskew,
                             "The scans are not motion-compensated: read_scan(deskew=True) moves them first.")
      .def_property_readonly("calibration", [](const io::KittiSequence& s) { return from_pose(s.calibration().Tr); },
                             "KITTI's Tr (velodyne -> cam0), (4, 4); the identity for other sources.")
      .def_property_readonly(
          "poses",
          [](const io::KittiSequence& s) {
            PoseList out;
            for (std::size_t f = 0; f < s.num_poses(); ++f) out.push_back(s.pose_velo(f));
            return from_poses(out);
          },
          "(P, 4, 4) velodyne poses in the world, one per line of the poses file (empty without poses).")
      .def("pose", [](const io::KittiSequence& s, std::size_t frame) { return from_pose(s.pose_velo(frame)); }, py::arg("frame"), "The velodyne pose of a frame, (4, 4).")
      .def("time", &io::KittiSequence::time, py::arg("frame"), "Seconds (0.1 s a frame without times).")
      .def(
          "read_scan",
          [](const io::KittiSequence& s, std::size_t frame, bool labels, bool deskew, const py::handle& motion) {
            if (!motion.is_none()) {
              const Pose T = to_pose(motion, "motion");
              py::gil_scoped_release release;
              return s.read_scan_deskewed(frame, T, labels);
            }
            py::gil_scoped_release release;
            return deskew ? s.read_scan_deskewed(frame, labels) : s.read_scan(frame, labels);
          },
          py::arg("frame"), py::arg("labels") = true, py::arg("deskew") = false, py::arg("motion") = py::none(),
          "Reads a frame's scan (and its labels). deskew=True: de-skewed with the sequence's own motion when "
          "needs_deskew (as the programs do for a scan placed with these poses); motion (4, 4): de-skewed with this "
          "revolution motion instead when needs_deskew, e.g. another sequence's revolution_motion(frame) for a scan "
          "placed with that sequence's poses (an odometry).")
      .def("revolution_motion", [](const io::KittiSequence& s, std::size_t frame) { return from_pose(s.revolution_motion(frame)); },
           py::arg("frame"), "The sensor's motion over the frame's revolution (from the poses), (4, 4).")
      .def("without_poses", &io::KittiSequence::without_poses,
           "A copy without poses (its scans shared): a drive whose poses are not a ground truth.")
      .def("scan_problems", [](const io::KittiSequence& s) { return problems_dict(s.scan_problems()); },
           "What the scans read so far held: empty scans, dropped non-finite and far returns, and their warnings.")
      .def("__repr__", [](const io::KittiSequence& s) {
        return "segmap.Sequence(" + s.sequence_dir().string() + ", " + std::to_string(s.frames().size()) + " scans)";
      });

  m.def(
      "open_kitti",
      [](const std::string& root, const std::string& sequence, const io::KittiReaderConfig& config) {
        return io::KittiSequence::open(root, sequence, config);
      },
      py::arg("root"), py::arg("sequence") = "00", py::arg("config") = io::KittiReaderConfig{},
      py::call_guard<py::gil_scoped_release>(),
      "A KITTI odometry folder: <root>/sequences/<sequence>/velodyne/*.bin, poses/<sequence>.txt, times, labels.");
  m.def(
      "open_sequence",
      [](const std::string& kitti, const std::string& sequence, const std::string& scans, const std::string& trajectory,
         const std::string& trajectory_format, const std::string& times, const std::string& bag, const std::string& topic,
         const std::string& odometry_topic, const std::string& tf_frame, const std::string& time_unit,
         const std::string& motion_compensated, const io::KittiReaderConfig& config) {
        app::ScanSourceOptions o;
        o.kitti = kitti;
        o.sequence = sequence;
        o.scans = scans;
        o.trajectory = trajectory;
        o.trajectory_format = trajectory_format;
        o.times = times;
        o.bag = bag;
        o.topic = topic;
        o.odometry_topic = odometry_topic;
        o.tf_frame = tf_frame;
        o.time_unit = time_unit;
        o.motion_compensated = motion_compensated;
        return app::open_scan_source(o, config);
      },
      py::kw_only(), py::arg("kitti") = "", py::arg("sequence") = "00", py::arg("scans") = "", py::arg("trajectory") = "",
      py::arg("trajectory_format") = "auto", py::arg("times") = "", py::arg("bag") = "", py::arg("topic") = "",
      py::arg("odometry_topic") = "", py::arg("tf_frame") = "", py::arg("time_unit") = "auto",
      py::arg("motion_compensated") = "", py::arg("config") = io::KittiReaderConfig{},
      py::call_guard<py::gil_scoped_release>(),
      "A drive from any source the programs read, with their options' names (--kitti, --scans, --bag, ...): "
      "exactly one of kitti, scans or bag.");
  m.def("bag_sources_available", &app::bag_sources_available, "Whether this build reads ROS 1 bags.");

  m.def("read_velodyne_bin", [](const std::string& path) { return from_point_cloud(io::read_velodyne_bin(path)); },
        py::arg("path"), "The raw (N, 4) float32 records of a KITTI .bin (nothing dropped).");
  m.def(
      "read_labels", [](const std::string& path) { return from_labels(io::read_labels(path)); }, py::arg("path"),
      "A SemanticKITTI .label file as (N,) uint32.");
  m.def(
      "read_poses", [](const std::string& path) { return from_poses(io::read_poses(path)); }, py::arg("path"),
      "A KITTI poses file (12 numbers a line) as (N, 4, 4) float64, as written (cam0 poses for KITTI's own).");
  m.def(
      "read_times",
      [](const std::string& path) {
        std::vector<double> t = io::read_times(path);
        const auto n = static_cast<py::ssize_t>(t.size());
        return owning_array(std::move(t), {n});
      },
      py::arg("path"), "A times.txt as (N,) float64 seconds (strictly increasing).");
  m.def(
      "read_calibration", [](const std::string& path) { return from_pose(io::read_calibration(path).Tr); },
      py::arg("path"), "Tr (velodyne -> cam0) of a KITTI calib.txt, (4, 4).");
  m.def(
      "read_point_cloud",
      [](const std::string& path) {
        io::PointCloudFile f = io::read_point_cloud_file(path);
        return from_points3(f.points);
      },
      py::arg("path"), "A PCD or PLY file's finite points as (N, 3) float32 (through PCL).");

  py::class_<io::KittiWriter>(m, "KittiWriter",
                              "Writes a drive in the KITTI layout under <root>/sequences/<sequence>; every file atomically.")
      .def(py::init([](const std::string& root, const std::string& sequence) { return io::KittiWriter(root, sequence); }),
           py::arg("root"), py::arg("sequence") = "00")
      .def(
          "write_scan",
          [](const io::KittiWriter& w, std::size_t frame, const py::handle& points) {
            w.write_scan(frame, to_point_cloud(points, "points"));
          },
          py::arg("frame"), py::arg("points"), "velodyne/<frame>.bin from (N, 4) float32.")
      .def(
          "write_labels",
          [](const io::KittiWriter& w, std::size_t frame, const py::handle& labels) {
            const auto a = checked_array<std::uint32_t>(labels, "labels", {-1}, "a (N,) uint32 array");
            std::vector<PointLabel> l;
            for (py::ssize_t i = 0; i < a.shape(0); ++i) l.push_back(PointLabel::decode(a.at(i)));
            w.write_labels(frame, l);
          },
          py::arg("frame"), py::arg("labels"), "labels/<frame>.label from (N,) uint32 SemanticKITTI labels.")
      .def(
          "write_poses",
          [](const io::KittiWriter& w, const py::handle& poses) {
            // The library writes cam0 poses; with the identity calibration they are the velodyne's.
            w.write_poses(to_poses(poses, "poses"));
          },
          py::arg("poses"), "poses/<sequence>.txt from (N, 4, 4) (cam0 poses; the velodyne's with Tr = identity).")
      .def(
          "write_times",
          [](const io::KittiWriter& w, const std::vector<double>& times) { w.write_times(times); },
          py::arg("times"), "times.txt from seconds, one a scan (strictly increasing).")
      .def(
          "write_calibration",
          [](const io::KittiWriter& w, const py::handle& tr) {
            io::Calibration c;
            c.Tr = to_pose(tr, "Tr");
            w.write_calibration(c);
          },
          py::arg("Tr"), "calib.txt with Tr (velodyne -> cam0).");

  m.def(
      "segment_class_of", [](std::uint16_t semantic_id) { return static_cast<int>(segment_class_of(semantic_id)); },
      py::arg("semantic_id"), "The paper's class of a SemanticKITTI id: 0 other, 1 vehicle, 2 building.");
  m.def(
      "segment_class_colour",
      [](int semantic_class) {
        const auto c = segment_class_colour(semantic_class);
        return py::make_tuple(c[0], c[1], c[2]);
      },
      py::arg("semantic_class"),
      "(r, g, b) 0-255 of a class in exported clouds and the viewer: other green, vehicle red, building blue, "
      "unknown grey.");
  m.def("segment_class_name", &segment_class_label, py::arg("semantic_class"),
        "'unknown' (-1), 'other', 'vehicle', 'building'.");
  m.def("semantic_name", &semantic_name, py::arg("semantic_id"), "SemanticKITTI's name of an id ('car', ...).");
}

}  // namespace segmap::python
