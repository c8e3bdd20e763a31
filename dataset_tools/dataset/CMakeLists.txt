# Dataset extraction: ground-truth correspondences (exact convex-hull Jaccard), classes,
# HDF5 output; the segmap-dataset executable.
add_library(segmap_dataset_tools STATIC
  convex_polytope.cpp
  ground_truth.cpp
  dataset_merge.cpp
  extraction.cpp)
target_include_directories(segmap_dataset_tools PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(segmap_dataset_tools PUBLIC segmap PRIVATE Qhull::qhullcpp Qhull::qhull_r Threads::Threads segmap_warnings)
target_link_libraries(segmap_dataset_tools PUBLIC segmap_app)

segmap_add_app(segmap-dataset dataset_app.cpp)
target_link_libraries(segmap-dataset PRIVATE segmap_dataset_tools segmap_source)
