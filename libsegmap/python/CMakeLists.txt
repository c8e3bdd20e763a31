# The `segmap` Python module (docs/python.md): pybind11 bindings of libsegmap's public API, built when
# pybind11 and the Python headers are found (SEGMAP_REQUIRE_PYTHON=ON makes their absence an error, as
# scripts/test.sh does). In the build tree it is the package ${CMAKE_BINARY_DIR}/python/segmap
# (PYTHONPATH=build/python); `cmake --install` puts it in SEGMAP_PYTHON_INSTALL_DIR.
option(SEGMAP_BUILD_PYTHON "Build the segmap Python module (needs pybind11-dev, python3-dev)" ON)
option(SEGMAP_REQUIRE_PYTHON "Fail the configuration when the Python module cannot be built" OFF)
if(NOT SEGMAP_BUILD_PYTHON)
  return()
endif()
if(SEGMAP_SANITIZE)
  # An instrumented extension cannot load into Debian's uninstrumented interpreter.
  message(STATUS "segmap: Python module not built with SEGMAP_SANITIZE")
  return()
endif()
# Debian's interpreter, not another one first on PATH (pyenv and the like): the module is built for it.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python 3.8 COMPONENTS Interpreter Development.Module)
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.6 CONFIG QUIET)
if(NOT Python_FOUND OR NOT pybind11_FOUND)
  if(SEGMAP_REQUIRE_PYTHON)
    message(FATAL_ERROR "segmap: the Python module needs pybind11 and the Python headers (scripts/install-deps.sh "
                        "installs pybind11-dev and python3-dev)")
  endif()
  message(STATUS "segmap: Python module not built (no pybind11 or Python headers)")
  return()
endif()
message(STATUS "segmap: Python module for ${Python_EXECUTABLE} (${Python_VERSION}), pybind11 ${pybind11_VERSION}")
set(SEGMAP_PYTHON_EXECUTABLE ${Python_EXECUTABLE} CACHE INTERNAL "The interpreter the module is built for (tests/python)")

set(SEGMAP_PYTHON_DIR ${CMAKE_BINARY_DIR}/python)
pybind11_add_module(segmap_python MODULE NO_EXTRAS
  src/module.cpp src/arrays.cpp src/bind_config.cpp src/bind_io.cpp src/bind_segmentation.cpp
  src/bind_description.cpp src/bind_recognition.cpp src/bind_localization.cpp src/bind_evaluation.cpp)
# The apps' folder: localize_config.hpp, segmap-localize's whole configuration (LocalizeConfig).
target_include_directories(segmap_python PRIVATE ${PROJECT_SOURCE_DIR}/libsegmap/apps)
target_link_libraries(segmap_python PRIVATE segmap segmap_cnn segmap_source segmap_app segmap_warnings)
set_target_properties(segmap_python PROPERTIES
  OUTPUT_NAME _segmap
  LIBRARY_OUTPUT_DIRECTORY ${SEGMAP_PYTHON_DIR}/segmap)
configure_file(segmap/__init__.py ${SEGMAP_PYTHON_DIR}/segmap/__init__.py @ONLY)
configure_file(segmap/__init__.pyi ${SEGMAP_PYTHON_DIR}/segmap/__init__.pyi COPYONLY)
configure_file(segmap/py.typed ${SEGMAP_PYTHON_DIR}/segmap/py.typed COPYONLY)

# Installed where Debian's interpreter looks for /usr/local packages (override for another prefix).
set(SEGMAP_PYTHON_INSTALL_DIR "lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages"
    CACHE STRING "Where cmake --install puts the segmap package (relative to the prefix, or absolute)")
if(IS_ABSOLUTE "${SEGMAP_PYTHON_INSTALL_DIR}")
  set(_py_abs "${SEGMAP_PYTHON_INSTALL_DIR}")
else()
  set(_py_abs "${CMAKE_INSTALL_PREFIX}/${SEGMAP_PYTHON_INSTALL_DIR}")
endif()
file(RELATIVE_PATH _py_to_lib "${_py_abs}/segmap" "${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_LIBDIR}")
set_target_properties(segmap_python PROPERTIES INSTALL_RPATH "$ORIGIN/${_py_to_lib}")
install(TARGETS segmap_python LIBRARY DESTINATION ${SEGMAP_PYTHON_INSTALL_DIR}/segmap)
install(FILES ${SEGMAP_PYTHON_DIR}/segmap/__init__.py segmap/__init__.pyi segmap/py.typed
        DESTINATION ${SEGMAP_PYTHON_INSTALL_DIR}/segmap)
