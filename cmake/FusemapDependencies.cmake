# Third-party packages, all from Debian 12 (scripts/install-deps.sh installs them).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Ceres 2.1 REQUIRED)
find_package(TBB REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nanoflann REQUIRED)
find_package(Threads REQUIRED)

# The BLAS behind CHOLMOD's supernodal factorization is the one Debian's alternatives select for
# libblas.so.3 (OpenBLAS once scripts/install-deps.sh has installed it). Ceres' exported link
# interface also names ATLAS's libf77blas, which would otherwise come first in the load order and
# win the symbol lookup; libblas.so.3 is therefore made the executables' first BLAS dependency.
find_library(FUSEMAP_BLAS_LIBRARY NAMES libblas.so.3 blas REQUIRED)
if(NOT TARGET fusemap_blas)
  add_library(fusemap_blas INTERFACE)
  target_link_libraries(fusemap_blas INTERFACE
    "-Wl,--push-state,--no-as-needed" ${FUSEMAP_BLAS_LIBRARY} "-Wl,--pop-state")
endif()

# GeographicLib ships only a Find module on Debian.
list(APPEND CMAKE_MODULE_PATH /usr/share/cmake/geographiclib)
find_package(GeographicLib REQUIRED)
if(NOT TARGET fusemap_geographiclib)
  add_library(fusemap_geographiclib INTERFACE)
  target_include_directories(fusemap_geographiclib SYSTEM INTERFACE ${GeographicLib_INCLUDE_DIRS})
  target_link_libraries(fusemap_geographiclib INTERFACE ${GeographicLib_LIBRARIES})
endif()

# ROS1 bag input (librosbag-storage-dev and the message packages, no ROS install). Its catkin
# config and pkg-config file are unusable without ROS, so the pieces are found one by one.
if(NOT TARGET fusemap_rosbag)
  find_path(ROSBAG_INCLUDE_DIR rosbag/bag.h REQUIRED)
  find_path(ROS_MSGS_INCLUDE_DIR sensor_msgs/PointCloud2.h REQUIRED)
  set(rosbag_libs)
  foreach(lib rosbag_storage roscpp_serialization rostime cpp_common console_bridge
              boost_filesystem roslz4 bz2)
    find_library(ROSBAG_LIB_${lib} ${lib} REQUIRED)
    list(APPEND rosbag_libs ${ROSBAG_LIB_${lib}})
  endforeach()
  add_library(fusemap_rosbag INTERFACE)
  target_include_directories(fusemap_rosbag SYSTEM INTERFACE ${ROSBAG_INCLUDE_DIR}
    ${ROS_MSGS_INCLUDE_DIR} /usr/include/pluginlib /usr/include/class_loader /usr/include/rcutils
    /usr/include/rcpputils /usr/include/ament_index_cpp)
  target_link_libraries(fusemap_rosbag INTERFACE ${rosbag_libs})
endif()

# ROS 2 bag input: the sqlite3 storage files through Debian's libsqlite3 (libsqlite3-dev). CMake's
# FindSQLite3 module provides the imported target SQLite::SQLite3.
find_package(SQLite3 REQUIRED)

if(FUSEMAP_BUILD_TESTS)
  find_package(GTest REQUIRED)
endif()
if(FUSEMAP_BUILD_BENCH)
  find_package(benchmark REQUIRED)
endif()
