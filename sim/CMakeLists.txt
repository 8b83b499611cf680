# The simulator: procedural city drives (or a given pose file) with IMU, GNSS, wheel speed and a
# 64-beam lidar, written in KITTI raw layout with ground truth (see sim/README.md).
file(GLOB sim_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
fusemap_library(sim
  SOURCES ${sim_sources}
  DEPS fusemap::core fusemap::preintegration Eigen3::Eigen
  PRIVATE_DEPS fusemap::io yaml-cpp TBB::tbb fusemap_geographiclib)
