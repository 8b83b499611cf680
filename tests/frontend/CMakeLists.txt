fusemap_test(test_frontend
  SOURCES registration_test.cpp kitti_raw_odometry_test.cpp odometry_input_test.cpp
  deskew_test.cpp loop_closure_test.cpp keyframe_store_test.cpp tiled_map_test.cpp
  voxel_map_test.cpp odometry_recovery_test.cpp degeneracy_test.cpp rotation_first_test.cpp
  place_by_prior_test.cpp redeskew_test.cpp time_offset_test.cpp
  DEPS fusemap::frontend fusemap::io)

# Ray-casts a 150 m simulated drive (about a minute on two cores): not part of `make test`.
fusemap_test(test_frontend_sim
  SOURCES sim_odometry_test.cpp
  DEPS fusemap::frontend fusemap::sim
  LABELS long)

# The elevation offset: its re-projection and its estimate on a short simulated drive (seconds).
fusemap_test(test_frontend_elevation
  SOURCES elevation_test.cpp
  DEPS fusemap::frontend fusemap::sim)
