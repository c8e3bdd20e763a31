# trainer/: segmap_trainer (models, losses, data pipeline, training loop, export) and segmap-train.
# LibTorch is included by few translation units on purpose (each is a slow, memory-hungry compile):
# model.cpp, losses.cpp, training.cpp, semantic_head.cpp and distributed.cpp; metrics_csv.cpp, the data
# pipeline and augmentation are torch-free.

add_library(segmap_trainer STATIC
  src/augmentation.cpp
  src/batches.cpp
  src/losses.cpp
  src/model.cpp
  src/schedule.cpp
  src/training.cpp
  src/semantic_head.cpp
  src/metrics_csv.cpp
  src/distributed.cpp
  src/launch.cpp
  src/local_launcher.cpp)
target_include_directories(segmap_trainer PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(segmap_trainer PUBLIC segmap segmap_cnn ${TORCH_LIBRARIES} Threads::Threads PRIVATE segmap_warnings)

segmap_add_app(segmap-train apps/train.cpp)
target_link_libraries(segmap-train PRIVATE segmap_trainer)
target_compile_definitions(segmap-train PRIVATE
  SEGMAP_TRAINER_SCRIPTS="${CMAKE_CURRENT_SOURCE_DIR}/scripts")
install(FILES scripts/plot_losses.py DESTINATION ${CMAKE_INSTALL_DATADIR}/segmap)

if(SEGMAP_BUILD_BENCH)
  add_executable(bench_trainer bench/bench_trainer.cpp)
  target_link_libraries(bench_trainer PRIVATE segmap_trainer segmap_warnings)
  set_target_properties(bench_trainer PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
  # The top level creates 'bench' after the components: attach once it exists.
  cmake_language(DEFER DIRECTORY ${PROJECT_SOURCE_DIR} CALL add_dependencies bench bench_trainer)
endif()
