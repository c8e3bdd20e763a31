// The `segmap` Python module (imported as segmap._segmap by the package segmap/__init__.py).

#include "common.hpp"
#include "segmap/common/error.hpp"

PYBIND11_MODULE(_segmap, m) {
  namespace py = pybind11;
  using namespace segmap::python;
  m.doc() = "SegMap: segment-based LiDAR mapping and localization (libsegmap's Python bindings).";

  // The library's errors, with its messages (they name the file, key or argument and the problem).
  static py::exception<segmap::Error> error(m, "Error", PyExc_RuntimeError);
  static py::exception<segmap::InputError> input_error(m, "InputError", error.ptr());
  static py::exception<segmap::ConfigError> config_error(m, "ConfigError", error.ptr());
  static py::exception<segmap::OutputError> output_error(m, "OutputError", error.ptr());
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const segmap::InputError& e) {
      input_error(e.what());
    } catch (const segmap::ConfigError& e) {
      config_error(e.what());
    } catch (const segmap::OutputError& e) {
      output_error(e.what());
    } catch (const segmap::Error& e) {
      error(e.what());
    }
  });
  error.doc() = "Base class of every error libsegmap raises on purpose.";
  input_error.doc() = "Bad or missing input data (files, scans, poses, labels, models).";
  config_error.doc() = "A configuration that cannot be used: unknown key, wrong type, out of range.";
  output_error.doc() = "Writing an output failed (disk full, permissions, ...).";

  bind_configs(m);
  bind_io(m);
  bind_segmentation(m);
  bind_description(m);
  bind_recognition(m);
  bind_localization(m);
  bind_odometry(m);
  bind_evaluation(m);
}
