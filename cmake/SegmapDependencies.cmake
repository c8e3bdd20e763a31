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
if(SEGMAP_BUILD_DATASET_TOOLS)
  find_package(embree 3 REQUIRED)   # target: embree
endif()
# LibTorch (CPU): the trainer, and libsegmap's TorchScript descriptor.
find_package(Torch REQUIRED)        # ${TORCH_LIBRARIES}, ${TORCH_INCLUDE_DIRS}
if(SEGMAP_BUILD_TESTS)
  find_package(Catch2 2 REQUIRED)
  # PCL only for test oracles and ICP; its find is slow and lists many VTK targets.
  find_package(PCL 1.13 REQUIRED COMPONENTS common search kdtree filters segmentation io registration)
endif()
