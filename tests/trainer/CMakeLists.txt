if(TARGET segmap_trainer)  # off with -DSEGMAP_BUILD_...=OFF
  segmap_add_test(test_trainer test_losses.cpp test_recipe.cpp test_training.cpp test_export.cpp test_app.cpp test_runtime.cpp
    test_augmentation.cpp
    LIBS segmap_trainer segmap_app)
  add_dependencies(test_trainer segmap-train)
endif()
if(TARGET segmap_trainer)
  segmap_add_test(test_trainer_distributed test_distributed.cpp LIBS segmap_trainer segmap_app)
  add_dependencies(test_trainer_distributed segmap-train)
endif()
