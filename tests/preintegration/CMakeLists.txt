fusemap_test(test_preintegration
  SOURCES scenario_test.cpp bias_jacobian_test.cpp monte_carlo_test.cpp imu_samples_test.cpp
          dense_reference_test.cpp per_axis_noise_test.cpp
  DEPS fusemap::preintegration)
