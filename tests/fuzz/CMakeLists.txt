# The fuzz targets of the input readers (tests/fuzz/fuzz_targets.hpp). In the main build: segmap-fuzz-replay,
# which writes the seed corpus with segmap's own writers and replays it and every crash regression
# under tests/fuzz/regressions/<target>/ through the targets, in every test run. Fuzzing itself
# (clang, libFuzzer, ASan + UBSan) is the separate project tests/fuzz/libfuzzer/: scripts/fuzz.sh.
add_executable(segmap-fuzz-replay fuzz_tool.cpp fuzz_targets.cpp)
target_link_libraries(segmap-fuzz-replay PRIVATE segmap segmap_app segmap_warnings)
add_test(NAME fuzz_replay_seeds_and_regressions
         COMMAND sh -c "rm -rf seeds && '$<TARGET_FILE:segmap-fuzz-replay>' seeds seeds && \
'$<TARGET_FILE:segmap-fuzz-replay>' all seeds '${CMAKE_CURRENT_SOURCE_DIR}/regressions'"
         WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(fuzz_replay_seeds_and_regressions PROPERTIES TIMEOUT 300 LABELS "unit;sanitize-ci")
add_dependencies(sanitize-ci segmap-fuzz-replay)
