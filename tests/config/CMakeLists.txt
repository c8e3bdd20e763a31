segmap_add_test(test_config test_config.cpp LIBS segmap_app)
add_dependencies(test_config segmap-kitti-info)
# Every YAML under configs/ loads in its program (the apps are built with the rest of the tree).
add_test(NAME shipped_configs
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_shipped_configs.sh ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(shipped_configs PROPERTIES LABELS e2e)
