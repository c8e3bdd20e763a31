// The segment map: insert described segments, retrieve the k nearest descriptors, save and load map files.

#include <limits>

#include "common.hpp"
#include "describer_holder.hpp"
#include "segmap/config/fields.hpp"
#include "segmap/localization/map_file.hpp"
#include "segmap/recognition/segment_map.hpp"

namespace segmap::python {

namespace {

using recognition::SegmentMap;
using recognition::SegmentMapConfig;

py::dict entry_dict(const SegmentMap& map, std::uint32_t slot) {
  const recognition::MapEntry e = map.entry(slot);
  py::dict d;
  d["slot"] = slot;
  d["id"] = e.id;
  d["centroid"] = from_vector3(e.centroid);
  d["frame"] = e.frame;
  d["time"] = e.time;
  d["semantic_class"] = e.semantic_class;
  d["source"] = e.source;
  d["num_points"] = e.num_points;
  d["alive"] = map.alive(slot);
  return d;
}

std::uint32_t checked_slot(const SegmentMap& map, std::int64_t slot) {
  if (slot < 0 || static_cast<std::size_t>(slot) >= map.slots())
    throw py::index_error("slot " + std::to_string(slot) + " is not in the map (it has " + std::to_string(map.slots()) +
                          " slots)");
  return static_cast<std::uint32_t>(slot);
}

}  // namespace

void bind_recognition(py::module_& m) {
  py::class_<SegmentMap>(
      m, "SegmentMap",
      "Described segments by slot: their ids, centroids, descriptors, and the k-nearest-descriptor retrieval. "
      "A slot whose segment was replaced by a larger duplicate is dead (alive is False); knn and within return "
      "live slots only.")
      .def(py::init([](int dim, const SegmentMapConfig& cfg) {
             config::validate(cfg);
             return SegmentMap(dim, cfg);
           }),
           py::arg("dim") = 0, py::arg("config") = SegmentMapConfig{},
           "An empty map of descriptors of `dim` values (0: fixed by the first add).")
      .def_property_readonly("dim", &SegmentMap::descriptor_dim)
      .def_property_readonly("config", &SegmentMap::config)
      .def("__len__", &SegmentMap::size, "Live segments.")
      .def_property_readonly("slots", &SegmentMap::slots, "Slots, dead ones included.")
      .def(
          "add",
          [](SegmentMap& map, std::uint64_t id, const py::handle& centroid, const py::handle& descriptor,
             std::uint64_t frame, double time, int semantic_class, std::uint16_t source, const py::handle& points) {
            recognition::MapSegment s;
            s.id = id;
            s.centroid = to_vector3(centroid, "centroid");
            s.frame = frame;
            s.time = time;
            s.semantic_class = static_cast<std::int16_t>(semantic_class);
            s.source = source;
            if (!points.is_none()) {
              s.points = to_points3(points, "points");
              s.num_points = static_cast<std::uint32_t>(s.points.size());
            }
            const auto d = checked_array<float>(descriptor, "descriptor", {map.descriptor_dim() > 0 ? map.descriptor_dim() : -1},
                                                "a (dim,) float32 array");
            const Eigen::Map<const Eigen::VectorXf> v(d.data(), d.shape(0));
            const auto r = map.insert(std::move(s), v);
            return py::make_tuple(r.inserted, r.replaced);
          },
          py::arg("id"), py::arg("centroid"), py::arg("descriptor"), py::arg("frame") = 0, py::arg("time") = 0.0,
          py::arg("semantic_class") = -1, py::arg("source") = 0, py::arg("points") = py::none(),
          "Inserts a segment (centroid (3,) float64 in the map frame, descriptor (dim,) float32), replacing smaller "
          "duplicates within config.duplicate_distance_m, or dropped for a larger one: (inserted, replaced).")
      .def(
          "knn",
          [](const SegmentMap& map, const py::handle& queries, std::size_t k) {
            const DescriptorMatrix q = descriptor_columns(queries, "queries", map.descriptor_dim());
            std::vector<std::vector<recognition::Neighbor>> nn;
            {
              py::gil_scoped_release release;
              nn = map.knn(q, k);
            }
            const auto rows = static_cast<py::ssize_t>(nn.size()), cols = static_cast<py::ssize_t>(k);
            py::array_t<std::int64_t> slots({rows, cols});
            py::array_t<float> dist({rows, cols});
            for (py::ssize_t i = 0; i < rows; ++i)
              for (py::ssize_t j = 0; j < cols; ++j) {
                const bool has = static_cast<std::size_t>(j) < nn[static_cast<std::size_t>(i)].size();
                const auto& n = has ? nn[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)] : recognition::Neighbor{};
                slots.mutable_at(i, j) = has ? static_cast<std::int64_t>(n.index) : -1;
                dist.mutable_at(i, j) = has ? n.distance : std::numeric_limits<float>::infinity();
              }
            return py::make_tuple(slots, dist);
          },
          py::arg("queries"), py::arg("k"),
          "The k nearest live segments of each query row (M, dim): (slots (M, k) int64, L2 distances (M, k) "
          "float32), nearest first; -1 and inf where the map has fewer than k.")
      .def(
          "within",
          [](const SegmentMap& map, const py::handle& point, double radius) {
            std::vector<std::uint32_t> s = map.within(to_vector3(point, "point"), radius);
            const auto n = static_cast<py::ssize_t>(s.size());
            return owning_array(std::move(s), {n});
          },
          py::arg("point"), py::arg("radius"), "Slots of the live segments whose centroids lie within radius of point.")
      .def("entry", [](const SegmentMap& map, std::int64_t slot) { return entry_dict(map, checked_slot(map, slot)); },
           py::arg("slot"), "A slot's fields: id, centroid, frame, time, semantic_class, source, num_points, alive.")
      .def(
          "descriptor",
          [](const SegmentMap& map, std::int64_t slot) {
            const Eigen::VectorXf d = map.descriptor(checked_slot(map, slot));
            return owning_array(std::vector<float>(d.data(), d.data() + d.size()), {d.size()});
          },
          py::arg("slot"), "A slot's descriptor as stored (int8 maps: decoded), (dim,) float32.")
      .def_property_readonly(
          "ids",
          [](const SegmentMap& map) {
            std::vector<std::uint64_t> v(map.slots());
            for (std::uint32_t i = 0; i < v.size(); ++i) v[i] = map.id(i);
            return owning_array(std::move(v), {static_cast<py::ssize_t>(map.slots())});
          },
          "(slots,) uint64 segment ids.")
      .def_property_readonly(
          "alive",
          [](const SegmentMap& map) {
            py::array_t<bool> a(static_cast<py::ssize_t>(map.slots()));
            for (std::uint32_t i = 0; i < map.slots(); ++i) a.mutable_at(i) = map.alive(i);
            return a;
          },
          "(slots,) bool.")
      .def_property_readonly(
          "centroids",
          [](const SegmentMap& map) {
            py::array_t<double> a({static_cast<py::ssize_t>(map.slots()), py::ssize_t{3}});
            for (std::uint32_t i = 0; i < map.slots(); ++i) {
              const Eigen::Vector3d c = map.centroid(i);
              for (int k = 0; k < 3; ++k) a.mutable_at(i, k) = c[k];
            }
            return a;
          },
          "(slots, 3) float64 centroids in the map frame.")
      .def_property_readonly(
          "descriptors",
          [](const SegmentMap& map) {
            const auto n = static_cast<py::ssize_t>(map.slots());
            const auto dim = static_cast<py::ssize_t>(map.descriptor_dim());
            py::array_t<float> a({n, dim});
            for (std::uint32_t i = 0; i < map.slots(); ++i) {
              const Eigen::VectorXf d = map.descriptor(i);
              std::copy(d.data(), d.data() + d.size(), a.mutable_data(i, 0));
            }
            return a;
          },
          "(slots, dim) float32 descriptors as stored.")
      .def_property_readonly(
          "frames",
          [](const SegmentMap& map) {
            std::vector<std::uint64_t> v(map.slots());
            for (std::uint32_t i = 0; i < v.size(); ++i) v[i] = map.entry(i).frame;
            return owning_array(std::move(v), {static_cast<py::ssize_t>(map.slots())});
          },
          "(slots,) uint64 frame of the observation each segment was described in.")
      .def_property_readonly(
          "semantic_classes",
          [](const SegmentMap& map) {
            std::vector<std::int16_t> v(map.slots());
            for (std::uint32_t i = 0; i < v.size(); ++i) v[i] = map.entry(i).semantic_class;
            return owning_array(std::move(v), {static_cast<py::ssize_t>(map.slots())});
          },
          "(slots,) int16 semantic class (-1 unknown).")
      .def("points", [](py::object self, std::int64_t slot) {
             const auto& map = self.cast<const SegmentMap&>();
             return view_points3(map.points(checked_slot(map, slot)), self);
           }, py::arg("slot"), "A slot's points (kept with config.keep_points), (N, 3) float32 view.")
      .def(
          "size_report",
          [](const SegmentMap& map) {
            const auto r = map.size_report();
            py::dict d;
            d["segments"] = r.segments;
            d["raw_point_bytes"] = r.raw_point_bytes;
            d["descriptor_bytes"] = r.descriptor_bytes;
            d["index_bytes"] = r.index_bytes;
            d["compression"] = r.compression();
            return d;
          },
          "Size against the raw segment points (the paper's compression figure).")
      .def_property_readonly("memory_bytes", &SegmentMap::memory_bytes)
      .def(
          "save",
          [](const SegmentMap& map, const std::string& path, const DescriberHolder& describer, const py::handle& scan_poses,
             bool with_points, const std::string& producer) {
            const PoseList poses = scan_poses.is_none() ? PoseList{} : to_poses(scan_poses, "scan_poses");
            py::gil_scoped_release release;
            localization::save_map_file(path, map, describer.get().signature(), poses, with_points, producer);
          },
          py::arg("path"), py::arg("describer"), py::arg("scan_poses") = py::none(), py::arg("with_points") = false,
          py::arg("producer") = "python",
          "Writes a map file (what segmap-localize --save-map writes, read by --map and segmap-map) atomically, "
          "stamped with the describer's signature.")
      .def("__repr__", [](const SegmentMap& map) {
        return "segmap.SegmentMap(" + std::to_string(map.size()) + " segments, dim " + std::to_string(map.descriptor_dim()) + ")";
      });

  py::class_<localization::MapFile>(m, "MapFile", "A loaded map file: the map, its descriptor and its scans' poses.")
      .def_readonly("map", &localization::MapFile::map)
      .def_property_readonly("descriptor", [](const localization::MapFile& f) { return f.descriptor.describe(); })
      .def_property_readonly("scan_poses", [](const localization::MapFile& f) { return from_poses(f.scan_poses); })
      .def_readonly("with_points", &localization::MapFile::with_points)
      .def_readonly("int8_descriptors", &localization::MapFile::int8_descriptors)
      .def_readonly("producer", &localization::MapFile::producer)
      .def(
          "check_describer",
          [](const localization::MapFile& f, const DescriberHolder& d, const std::string& path) {
            localization::check_map_descriptor(path, f.descriptor, d.get().signature());
          },
          py::arg("describer"), py::arg("path") = "map",
          "segmap.InputError when the describer's descriptors cannot be compared with the map's.");
  m.def(
      "load_map",
      [](const std::string& path, const SegmentMapConfig& config) { return localization::load_map_file(path, config); },
      py::arg("path"), py::arg("config") = SegmentMapConfig{}, py::call_guard<py::gil_scoped_release>(),
      "Reads a map file (segmap.InputError naming the file: not a map file, truncated, corrupt, ...).");
}

}  // namespace segmap::python
