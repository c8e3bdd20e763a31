# Every dependency comes from a Debian 12 package (scripts/install-deps.sh
# installs them all). Found here once so that all components agree.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nanoflann REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C CXX)
find_package(Threads REQUIRED)
if(SEGMAP_BUILD_TESTS)
  find_package(Catch2 2 REQUIRED)
endif()
