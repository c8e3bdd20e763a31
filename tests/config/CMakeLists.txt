segmap_add_test(test_config test_config.cpp LIBS segmap_app)
add_dependencies(test_config segmap-kitti-info)
