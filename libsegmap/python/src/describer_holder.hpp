#pragma once
// A describer as Python holds it: shared by the Python object and every Localizer / System built
// with it (which keep the holder alive), with a lock that serialises calls from Python.

#include <memory>
#include <mutex>

#include "common.hpp"
#include "segmap/description/segment_describer.hpp"
#include "segmap/recognition/descriptor_index.hpp"

namespace segmap::python {

struct DescriberHolder {
  explicit DescriberHolder(std::unique_ptr<description::SegmentDescriber> d) : describer(std::move(d)) {}
  description::SegmentDescriber& get() const { return *describer; }
  std::unique_ptr<description::SegmentDescriber> describer;
  std::mutex mutex;
};

/// Descriptor columns (one per segment) as an (M, D) float32 array that owns them (no copy).
py::array_t<float> descriptor_rows(DescriptorMatrix&& d);
/// An (M, D) float32 array as descriptor columns; `dim` > 0 checks D.
DescriptorMatrix descriptor_columns(const py::handle& obj, const char* arg, int dim);

}  // namespace segmap::python
