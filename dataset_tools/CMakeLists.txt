# dataset_tools: the LiDAR simulator and the dataset extraction, each in its folder.
foreach(sub simulator dataset)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt)
    add_subdirectory(${sub})
  endif()
endforeach()
