# io readers. One fusemap_test() per binary; append new ones below.
fusemap_test(test_io_kitti
  SOURCES kitti_velodyne_test.cpp kitti_time_test.cpp kitti_raw_test.cpp kitti_real_data_test.cpp
          kitti_odometry_test.cpp
  DEPS fusemap::io)
fusemap_test(test_io_kitti_sim SOURCES kitti_sim_roundtrip_test.cpp DEPS fusemap::io fusemap::sim)
fusemap_test(test_io_scan_folder SOURCES scan_folder_test.cpp pcd_compressed_test.cpp
  DEPS fusemap::io)
