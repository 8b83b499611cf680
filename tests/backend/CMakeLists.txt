fusemap_test(test_backend_factors SOURCES factor_jacobian_test.cpp DEPS fusemap::factors fusemap::backend)
fusemap_test(test_pose_graph_solver SOURCES pose_graph_solver_test.cpp DEPS fusemap::backend fusemap::io)
fusemap_test(test_pose_graph_outlier SOURCES pose_graph_outlier_test.cpp DEPS fusemap::backend)
fusemap_test(test_keyframe_graph SOURCES keyframe_graph_test.cpp nees_test.cpp consistency_test.cpp
  lidar_axis_scale_test.cpp wheel_noise_scale_test.cpp
  DEPS fusemap::backend fusemap::simulated_drive)
fusemap_test(test_absorbed_dimensions SOURCES absorbed_dimensions_test.cpp DEPS fusemap::backend)
fusemap_test(test_sparse_lm SOURCES sparse_lm_test.cpp DEPS fusemap::backend)
fusemap_test(test_chordal_initialization SOURCES chordal_initialization_test.cpp DEPS fusemap::backend)
fusemap_test(test_damping_switch SOURCES damping_switch_test.cpp DEPS fusemap::backend)
fusemap_test(test_gnss_correlation_graph SOURCES gnss_correlation_graph_test.cpp
  DEPS fusemap::backend fusemap::sim)
fusemap_test(test_gnss_error_state SOURCES gnss_error_state_test.cpp gnss_noise_estimate_test.cpp
  DEPS fusemap::factors fusemap::backend)
fusemap_test(test_wheel_noise_split SOURCES wheel_noise_split_test.cpp
  DEPS fusemap::factors fusemap::backend)
fusemap_test(test_lidar_loop_joint_scale SOURCES lidar_loop_joint_scale_test.cpp
  DEPS fusemap::backend fusemap::simulated_drive fusemap::eval)
fusemap_test(test_calibration_gate SOURCES calibration_gate_test.cpp DEPS fusemap::backend)
fusemap_test(test_lidar_jitter SOURCES lidar_jitter_test.cpp DEPS fusemap::backend)
