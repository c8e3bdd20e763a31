if(TARGET segmap_dataset_tools)
  segmap_add_test(test_dataset_tools test_convex_polytope.cpp test_ground_truth.cpp LIBS segmap_dataset_tools)
endif()
