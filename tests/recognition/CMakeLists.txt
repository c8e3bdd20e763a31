# libsegmap/recognition: descriptor index, segment map, geometric verification, max clique, ICP.
segmap_add_test(test_recognition
  test_descriptor_index.cpp
  test_max_clique.cpp
  test_geometry.cpp
  test_segment_map.cpp
  test_int8_descriptors.cpp)
