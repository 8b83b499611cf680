fusemap_test(test_preintegration
  SOURCES scenario_test.cpp bias_jacobian_test.cpp monte_carlo_test.cpp imu_samples_test.cpp
          dense_reference_test.cpp per_axis_noise_test.cpp scale_factor_test.cpp
          odometer_preintegration_test.cpp
  DEPS fusemap::preintegration)
# `fusemap imu-check`'s estimator, on simulated samples and on EuRoC's CSV (read by io).
fusemap_test(test_preintegration_imu_check SOURCES imu_check_test.cpp
  DEPS fusemap::io fusemap::preintegration)
