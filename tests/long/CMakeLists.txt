# Long accuracy runs on whole routes (label long: `make test-long`, never `make test`).
fusemap_test(test_kitti00_route
  SOURCES kitti00_route_test.cpp
  DEPS fusemap::pipeline fusemap::sim
  LABELS long)
if(TARGET test_kitti00_route)
  target_compile_definitions(test_kitti00_route PRIVATE FUSEMAP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endif()
fusemap_test(test_demo_gnss
  SOURCES demo_gnss_consistency_test.cpp
  DEPS fusemap::pipeline fusemap::sim
  LABELS long)
