# Readers and writers of every format. Sources are picked up by glob so that the format files
# (KITTI, PCD/PLY, TUM, g2o, ROS 1 and ROS 2 bags, EuRoC CSV) can be added independently.
file(GLOB io_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
if(io_sources)
fusemap_library(io
  SOURCES ${io_sources}
  DEPS fusemap::core Eigen3::Eigen
  PRIVATE_DEPS fusemap_geographiclib fusemap_rosbag SQLite::SQLite3 yaml-cpp Threads::Threads)
endif()
