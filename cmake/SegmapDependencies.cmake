# Every dependency comes from a Debian 12 package (scripts/install-deps.sh
# installs them all). Found here once so that all components agree.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nanoflann REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C CXX)
find_package(Threads REQUIRED)
find_package(Qhull REQUIRED)        # Qhull::qhullcpp Qhull::qhull_r
find_package(Ceres REQUIRED)        # Ceres::ceres
# Debian's Ceres links ATLAS's libf77blas.so.3. In a program that loads libsegmap and LibTorch,
# LibTorch's sgemm_ would then bind to ATLAS, ahead of the OpenBLAS that LibTorch was built for
# (2x slower training, 3x slower fully connected layers). libsegmap therefore lists the system BLAS
# (libblas.so.3: the alternative that libopenblas0-openmp provides) before Ceres, so it comes
# first in the dynamic linker's search order. Checked by the test "sgemm_ binds to OpenBLAS".
find_library(SEGMAP_BLAS_LIBRARY NAMES libblas.so.3 blas REQUIRED)
# FAISS (optional, libfaiss-dev; Debian 12: 1.7.3, a static libfaiss.a built -fPIC that needs OpenMP):
# the approximate index of recognition/approximate_index.hpp (issue #18). Without it libsegmap builds
# as before and map.index: faiss-ivf is a ConfigError. -DSEGMAP_WITH_FAISS=OFF ignores an installed one.
option(SEGMAP_WITH_FAISS "Use FAISS for the approximate map index when it is installed" ON)
set(SEGMAP_HAVE_FAISS OFF)
if(SEGMAP_WITH_FAISS)
  find_package(OpenMP QUIET COMPONENTS CXX)
  if(OpenMP_CXX_FOUND)
    find_package(faiss CONFIG QUIET)
  endif()
  if(faiss_FOUND AND TARGET faiss)
    set(SEGMAP_HAVE_FAISS ON)
    message(STATUS "FAISS found (${faiss_DIR}): approximate map index enabled")
  else()
    message(STATUS "FAISS not found: approximate map index disabled (map.index: exact)")
  endif()
endif()
if(SEGMAP_BUILD_DATASET_TOOLS)
  find_package(embree 3 REQUIRED)   # target: embree
endif()
# LibTorch (CPU): the trainer, and libsegmap's TorchScript descriptor.
find_package(Torch REQUIRED)        # ${TORCH_LIBRARIES}, ${TORCH_INCLUDE_DIRS}
# Distributed segmap-train: ProcessGroupGloo is compiled into libtorch_cpu, but its header includes Gloo's.
find_path(SEGMAP_GLOO_INCLUDE_DIR gloo/rendezvous/store.h)
if(NOT SEGMAP_GLOO_INCLUDE_DIR)
  message(FATAL_ERROR "gloo/rendezvous/store.h not found: apt-get install libgloo-dev (scripts/install-deps.sh)")
endif()
# PCL: its I/O for segmap_pcl (PCD/PLY prior maps, --map-cloud); the tests also use it as an oracle
# and for ICP. Its find is slow and lists many VTK targets: link only the components needed.
set(_segmap_pcl_components common io)
if(SEGMAP_BUILD_TESTS)
  find_package(Catch2 2 REQUIRED)
  list(APPEND _segmap_pcl_components search kdtree filters segmentation registration)
endif()
find_package(PCL 1.13 REQUIRED COMPONENTS ${_segmap_pcl_components})
