# libsegmap/recognition: descriptor index, segment map, geometric verification, max clique, ICP.
segmap_add_test(test_recognition
  test_descriptor_index.cpp
  test_max_clique.cpp
  test_geometry.cpp
  test_segment_map.cpp
  test_int8_descriptors.cpp
  test_approximate_index.cpp)
# The FAISS backend of the approximate index: only when CMake found FAISS.
if(SEGMAP_HAVE_FAISS)
  target_sources(test_recognition PRIVATE test_approximate_index_faiss.cpp)
endif()
