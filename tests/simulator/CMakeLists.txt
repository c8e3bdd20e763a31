if(TARGET segmap_simulator)  # off with -DSEGMAP_BUILD_...=OFF
  segmap_add_test(test_simulator test_ray_caster.cpp test_drive_odometry.cpp test_scans.cpp test_simulate_app.cpp
    LIBS segmap_simulator segmap_app)
  add_dependencies(test_simulator segmap-simulate segmap-kitti-info)
endif()
