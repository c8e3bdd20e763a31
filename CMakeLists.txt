cmake_minimum_required(VERSION 3.18)
# FindHDF5 needs the C language enabled.
project(segmap VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SEGMAP_WERROR "Treat warnings in segmap's own code as errors" OFF)
option(SEGMAP_BUILD_TESTS "Build the Catch2 test suite" ON)
option(SEGMAP_BUILD_BENCH "Build the benchmarks (target 'bench')" ON)
option(SEGMAP_BUILD_TRAINER "Build trainer/ (needs LibTorch)" ON)
option(SEGMAP_BUILD_DATASET_TOOLS "Build dataset_tools/ (simulator needs Embree)" ON)
option(SEGMAP_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer (scripts/test.sh --sanitize)" OFF)
if(SEGMAP_SANITIZE)
  # Every target of this project; the Debian libraries it links stay uninstrumented. -O1 (after the
  # build type's -O3, so it wins) compiles faster than -O3 under the sanitizers (docs/architecture.md,
  # "Bad input: invariants checked at open") and still runs the tests at a usable speed.
  add_compile_options(-O1 -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()

# Two cores: recompiles matter. Use ccache when the machine has it.
find_program(SEGMAP_CCACHE ccache)
if(SEGMAP_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${SEGMAP_CCACHE})
  set(CMAKE_C_COMPILER_LAUNCHER ${SEGMAP_CCACHE})
endif()

# Warnings for our own targets only (third-party headers come in as SYSTEM
# through imported targets, so they do not trip -Werror).
add_library(segmap_warnings INTERFACE)
target_compile_options(segmap_warnings INTERFACE
  -Wall -Wextra -Wshadow=local -Wnon-virtual-dtor -Wcast-align -Wunused
  $<$<BOOL:${SEGMAP_WERROR}>:-Werror>)

include(GNUInstallDirs)
include(cmake/SegmapDependencies.cmake)

if(SEGMAP_BUILD_BENCH)
  # Components attach their benchmark executables with add_dependencies(bench ...).
  add_custom_target(bench)
endif()

add_subdirectory(libsegmap)
if(SEGMAP_BUILD_DATASET_TOOLS)
  add_subdirectory(dataset_tools)
endif()
if(SEGMAP_BUILD_TRAINER)
  add_subdirectory(trainer)
endif()

if(SEGMAP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

