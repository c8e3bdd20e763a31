// Describers: segments ((N, 3) arrays) in, one descriptor row per segment out; the CNN's decoder and
// semantic head.

#include "common.hpp"
#include "describer_holder.hpp"
#include "segmap/common/error.hpp"
#include "segmap/description/cnn_descriptor.hpp"
#include "segmap/description/segment_describer.hpp"

namespace segmap::python {

namespace {

using description::SegmentDescriber;

std::vector<std::vector<Eigen::Vector3f>> to_segments(const py::handle& segments) {
  if (py::isinstance<py::array>(segments) || !py::isinstance<py::sequence>(segments) || py::isinstance<py::str>(segments))
    throw py::value_error("segments: expected a list of (N, 3) float32 arrays, got a " +
                          std::string(py::str(py::type::of(segments).attr("__name__"))));
  std::vector<std::vector<Eigen::Vector3f>> out;
  std::size_t i = 0;
  for (const auto& s : segments) {
    const std::string arg = "segments[" + std::to_string(i++) + "]";
    out.push_back(to_points3(s, arg.c_str()));
  }
  return out;
}

std::vector<const std::vector<Eigen::Vector3f>*> pointers(const std::vector<std::vector<Eigen::Vector3f>>& segs) {
  std::vector<const std::vector<Eigen::Vector3f>*> out;
  for (const auto& s : segs) out.push_back(&s);
  return out;
}

}  // namespace

py::array_t<float> descriptor_rows(DescriptorMatrix&& d) {
  // One column per segment, column-major: the memory of an (M, D) row-major array.
  const py::ssize_t dim = d.rows(), n = d.cols();
  auto* holder = new DescriptorMatrix(std::move(d));
  py::capsule owner(holder, [](void* p) { delete static_cast<DescriptorMatrix*>(p); });
  return py::array_t<float>({n, dim}, holder->data(), owner);
}

DescriptorMatrix descriptor_columns(const py::handle& obj, const char* arg, int dim) {
  const std::string expected = dim > 0 ? "an (M, " + std::to_string(dim) + ") float32 array" : "an (M, D) float32 array";
  const auto a = checked_array<float>(obj, arg, {-1, dim > 0 ? dim : -1}, expected.c_str());
  return Eigen::Map<const DescriptorMatrix>(a.data(), a.shape(1), a.shape(0));
}

void bind_description(py::module_& m) {
  py::class_<DescriberHolder, std::shared_ptr<DescriberHolder>>(
      m, "Describer",
      "A segment descriptor: segmap.EigenDescriber() or segmap.CnnDescriber(model). One describer serves one "
      "thread at a time (a Localizer or System using it describes on its own worker).")
      .def_property_readonly("dim", [](const DescriberHolder& h) { return h.get().dim(); }, "Values per descriptor.")
      .def_property_readonly("name", [](const DescriberHolder& h) { return h.get().name(); }, "'eigen' or 'cnn'.")
      .def_property_readonly("signature", [](const DescriberHolder& h) { return h.get().signature().describe(); },
                             "What makes descriptors comparable (stored in map files and checked on loading).")
      .def_property_readonly("can_classify", [](const DescriberHolder& h) { return h.get().can_classify(); })
      .def_property_readonly("can_reconstruct", [](const DescriberHolder& h) { return h.get().can_reconstruct(); })
      .def(
          "describe",
          [](DescriberHolder& h, const py::handle& segments) {
            const auto segs = to_segments(segments);
            DescriptorMatrix d;
            {
              py::gil_scoped_release release;
              std::lock_guard<std::mutex> lock(h.mutex);
              d = h.get().describe(pointers(segs));
            }
            return descriptor_rows(std::move(d));
          },
          py::arg("segments"),
          "Descriptors of segments, each an (N, 3) float32 array of world-frame points (z up): (M, dim) float32.")
      .def(
          "reconstruct",
          [](DescriberHolder& h, const py::handle& segments, const py::handle& descriptors, float threshold) {
            const auto segs = to_segments(segments);
            const DescriptorMatrix d = descriptor_columns(descriptors, "descriptors", h.get().dim());
            if (static_cast<std::size_t>(d.cols()) != segs.size())
              throw py::value_error("descriptors: " + std::to_string(d.cols()) + " rows for " + std::to_string(segs.size()) +
                                    " segments (one descriptor per segment)");
            if (!h.get().can_reconstruct())
              throw ConfigError("this describer (" + h.get().signature().describe() + ") has no decoder");
            std::vector<std::vector<Eigen::Vector3f>> pts;
            {
              py::gil_scoped_release release;
              std::lock_guard<std::mutex> lock(h.mutex);
              pts = h.get().reconstruct(pointers(segs), d, threshold);
            }
            py::list out;
            for (const auto& p : pts) out.append(from_points3(p));
            return out;
          },
          py::arg("segments"), py::arg("descriptors"), py::arg("threshold") = 0.5f,
          "Points decoded from each descriptor, placed where its segment is (the decoder's occupied cells above "
          "threshold): a list of (K, 3) float32 arrays.")
      .def(
          "classify",
          [](DescriberHolder& h, const py::handle& descriptors) {
            const DescriptorMatrix d = descriptor_columns(descriptors, "descriptors", h.get().dim());
            std::vector<int> c;
            {
              py::gil_scoped_release release;
              std::lock_guard<std::mutex> lock(h.mutex);
              c = h.get().classify(d);
            }
            const auto n = static_cast<py::ssize_t>(c.size());
            return owning_array(std::move(c), {n});
          },
          py::arg("descriptors"),
          "Semantic class of each descriptor row (0 other, 1 vehicle, 2 building), -1 without a semantic head.")
      .def("__repr__", [](const DescriberHolder& h) { return "segmap.Describer(" + h.get().signature().describe() + ")"; });

  m.def(
      "EigenDescriber",
      [](const description::EigenDescriberConfig& config) {
        return std::make_shared<DescriberHolder>(description::make_eigen_describer(config));
      },
      py::arg("config") = description::EigenDescriberConfig{},
      "The eigenvalue-feature baseline descriptor (no model).");
  m.def(
      "CnnDescriber",
      [](const std::string& model, const description::CnnDescriberConfig& config) {
        py::gil_scoped_release release;
        return std::make_shared<DescriberHolder>(description::make_cnn_describer(model, config));
      },
      py::arg("model"), py::arg("config") = description::CnnDescriberConfig{},
      "The TorchScript CNN of a model file that segmap-train exported (segmap.InputError naming the file when it "
      "cannot be used).");
}

}  // namespace segmap::python
