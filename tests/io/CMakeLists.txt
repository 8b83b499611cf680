# io readers. One fusemap_test() per binary; append new ones below.
fusemap_test(test_io_kitti
  SOURCES kitti_velodyne_test.cpp kitti_time_test.cpp kitti_raw_test.cpp kitti_real_data_test.cpp
          kitti_odometry_test.cpp
  DEPS fusemap::io)
# Inputs the fuzz targets (fuzz/) found to break a reader.
fusemap_test(test_io_readers SOURCES fuzz_regression_test.cpp DEPS fusemap::io)
fusemap_test(test_io_kitti_sim SOURCES kitti_sim_roundtrip_test.cpp DEPS fusemap::io fusemap::sim)
# ROS 2 bags: written here with sqlite3 and a CDR writer, read against the ROS 1 reader.
fusemap_test(test_io_rosbag2
  SOURCES rosbag2_reader_test.cpp rosbag2_bad_input_test.cpp bag_fuzz_regression_test.cpp
  DEPS fusemap::io fusemap_ros1_messages SQLite::SQLite3)
fusemap_test(test_io_rosbag2_pipeline SOURCES rosbag2_pipeline_test.cpp
  DEPS fusemap::pipeline fusemap::sim fusemap::io fusemap_ros1_messages SQLite::SQLite3)
fusemap_test(test_io_scan_folder SOURCES scan_folder_test.cpp pcd_compressed_test.cpp
  DEPS fusemap::io)
fusemap_test(test_io_rosbag SOURCES rosbag_input_test.cpp DEPS fusemap::io fusemap_ros1_messages)
if(TARGET test_io_rosbag)
  # The bag reader's internal tf2_msgs/TFMessage type, to write /tf_static in the test bags.
  target_include_directories(test_io_rosbag PRIVATE ${CMAKE_SOURCE_DIR}/io/src)
endif()
# ROS 1 bags written here record by record: what the reader takes, and what it refuses.
fusemap_test(test_io_rosbag_reader SOURCES rosbag_reader_test.cpp DEPS fusemap::io fusemap_ros1_messages)
fusemap_test(test_io_rosbag_regressions SOURCES rosbag_fuzz_regression_test.cpp
  DEPS fusemap::io fusemap_ros1_messages)
# Point-cloud, trajectory and EuRoC CSV files.
fusemap_test(test_io_files SOURCES pcd_ply_test.cpp trajectory_io_test.cpp euroc_csv_test.cpp
  DEPS fusemap::io)
# g2o pose-graph files, and the projection of information matrices that are not positive definite.
fusemap_test(test_io_g2o SOURCES g2o_test.cpp information_projection_test.cpp DEPS fusemap::io)
fusemap_test(test_io_sensor_log SOURCES sensor_log_test.cpp DEPS fusemap::io)
