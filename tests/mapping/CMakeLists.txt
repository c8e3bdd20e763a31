# libsegmap/mapping: the voxel hash index and the local map.
segmap_add_test(test_mapping test_local_map.cpp)
