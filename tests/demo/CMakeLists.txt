# scripts/demo.sh --quick end to end (the README's first command in its tiny form), then a
# check of everything it promises: outputs exist and are non-empty, the report's numbers
# parse, and SegMap beats chance on ROC AUC.
if(TARGET segmap-simulate AND TARGET segmap-train AND TARGET segmap-localize)
  add_test(NAME demo_quick
    COMMAND ${CMAKE_COMMAND} -E env SEGMAP_BUILD_DIR=${CMAKE_BINARY_DIR}
      bash ${CMAKE_CURRENT_SOURCE_DIR}/check_demo.sh ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/demo-out)
  # Its output is the fixture demo_quick_out (tests/python/test_quick_demo.py reads it).
  set_tests_properties(demo_quick PROPERTIES TIMEOUT 1500 FIXTURES_SETUP demo_quick_out LABELS e2e)
endif()
