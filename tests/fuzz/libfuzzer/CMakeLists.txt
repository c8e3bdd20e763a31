# libFuzzer builds of the fuzz targets: a project of its own, configured with clang,
# compiling only the readers it fuzzes from libsegmap's sources, with ASan and UBSan. Use it through
# scripts/fuzz.sh (which configures it in build-fuzz/):
#
#   CC=clang-14 CXX=clang++-14 cmake -S tests/fuzz/libfuzzer -B build-fuzz -G Ninja && cmake --build build-fuzz
#   build-fuzz/fuzz_scan CORPUS_DIR -max_total_time=60
cmake_minimum_required(VERSION 3.18)
project(segmap_fuzz LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "segmap fuzz targets need clang (libFuzzer): configure with CC=clang-14 CXX=clang++-14 "
                      "(Debian: apt-get install clang-14 libclang-rt-14-dev; scripts/fuzz.sh does all this)")
endif()
find_program(SEGMAP_CCACHE ccache)
if(SEGMAP_CCACHE)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${SEGMAP_CCACHE})
endif()

set(ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../../..)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nanoflann REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C CXX)

# -O1 with frame pointers: readable sanitizer traces at a usable speed.
set(SANITIZE -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
add_compile_options(-O1 -g ${SANITIZE})
add_link_options(${SANITIZE})

# The readers, straight from libsegmap's sources (instrumented for coverage), and the targets.
add_library(segmap_fuzz_readers STATIC
  ${ROOT}/libsegmap/src/io/kitti.cpp
  ${ROOT}/libsegmap/src/common/printable.cpp
  ${ROOT}/libsegmap/src/io/point_cloud2.cpp
  ${ROOT}/libsegmap/src/io/trajectory_file.cpp
  ${ROOT}/libsegmap/src/io/text_numbers.cpp
  ${ROOT}/libsegmap/src/io/atomic_file.cpp
  ${ROOT}/libsegmap/src/io/semantic_classes.cpp
  ${ROOT}/libsegmap/src/dataset/dataset_hdf5.cpp
  ${ROOT}/libsegmap/src/dataset/segment_dataset.cpp
  ${ROOT}/libsegmap/src/localization/map_file.cpp
  ${ROOT}/libsegmap/src/description/segment_describer.cpp
  ${ROOT}/libsegmap/src/description/eigenvalue_features.cpp
  ${ROOT}/libsegmap/src/recognition/segment_map.cpp
  # SegmentMap's descriptor store; built without FAISS here (a map file holding a FAISS index is a
  # ConfigError naming the file), so faiss_ivf.cpp stays out.
  ${ROOT}/libsegmap/src/recognition/approximate_index.cpp
  ${ROOT}/libsegmap/src/recognition/descriptor_index.cpp
  ${ROOT}/libsegmap/src/recognition/descriptor_quantiser.cpp
  ${ROOT}/libsegmap/src/recognition/centroid_index.cpp
  ${ROOT}/libsegmap/src/app/yaml_config.cpp
  ${ROOT}/tests/fuzz/fuzz_targets.cpp)
target_compile_options(segmap_fuzz_readers PRIVATE -fsanitize=fuzzer-no-link)
target_include_directories(segmap_fuzz_readers PUBLIC ${ROOT}/libsegmap/include ${ROOT}/tests/fuzz)
target_link_libraries(segmap_fuzz_readers PUBLIC Eigen3::Eigen nanoflann::nanoflann yaml-cpp hdf5::hdf5_cpp hdf5::hdf5)

set(SEGMAP_FUZZ_TARGETS scan labels poses calib times yaml dataset map trajectory cloud2)
foreach(t ${SEGMAP_FUZZ_TARGETS})
  add_executable(fuzz_${t} ${ROOT}/tests/fuzz/libfuzzer_main.cpp)
  target_compile_definitions(fuzz_${t} PRIVATE SEGMAP_FUZZ_TARGET="${t}")
  target_compile_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(fuzz_${t} PRIVATE segmap_fuzz_readers)
endforeach()
# The seed writer and replayer, sanitized too: scripts/fuzz.sh --replay runs regressions under ASan.
add_executable(segmap-fuzz-replay ${ROOT}/tests/fuzz/fuzz_tool.cpp)
target_link_libraries(segmap-fuzz-replay PRIVATE segmap_fuzz_readers)
