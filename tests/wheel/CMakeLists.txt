fusemap_test(test_wheel_rosbag_regressions SOURCES rosbag_fuzz_regression_test.cpp
  DEPS fusemap::io fusemap_rosbag)
fusemap_test(test_wheel_preintegration SOURCES odometer_preintegration_test.cpp
  DEPS fusemap::preintegration)
fusemap_test(test_wheel_factor SOURCES odometer_factor_test.cpp DEPS fusemap::factors)
fusemap_test(test_wheel_rosbag SOURCES rosbag_reader_test.cpp DEPS fusemap::io fusemap_rosbag)
