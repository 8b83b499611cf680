# The mapping pipeline: a sensor log (KITTI raw drive or ROS bag) through lidar odometry, key
# frames, the key-frame graph and loop closure to an optimized trajectory, a map and a report.
file(GLOB pipeline_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
fusemap_library(pipeline
  SOURCES ${pipeline_sources}
  DEPS fusemap::io fusemap::frontend fusemap::backend fusemap::eval Eigen3::Eigen
  PRIVATE_DEPS yaml-cpp nlohmann_json::nlohmann_json Threads::Threads TBB::tbb)
