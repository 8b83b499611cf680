# io readers. One fusemap_test() per binary; append new ones below.
fusemap_test(test_io_kitti
  SOURCES kitti_velodyne_test.cpp kitti_time_test.cpp kitti_raw_test.cpp kitti_real_data_test.cpp
          kitti_odometry_test.cpp
  DEPS fusemap::io)
# Inputs the fuzz targets (fuzz/) found to break a reader.
fusemap_test(test_io_readers SOURCES fuzz_regression_test.cpp DEPS fusemap::io)
fusemap_test(test_io_kitti_sim SOURCES kitti_sim_roundtrip_test.cpp DEPS fusemap::io fusemap::sim)
