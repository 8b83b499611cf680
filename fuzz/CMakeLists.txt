# libFuzzer targets, one per reader (see fuzz_support.h for the rule each one checks). Configured
# with clang in a build folder of their own: `make fuzz` / `make fuzz-ci` (FUSEMAP_FUZZ=ON).
# Only what the targets link is built (the fusemap_fuzzers target); readers outside io/ are
# compiled into their target from their one source file.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "FUSEMAP_FUZZ=ON needs clang (CC=clang CXX=clang++)")
endif()

add_custom_target(fusemap_fuzzers)

# fusemap_fuzz_target(NAME SOURCES ... DEPS ... [INCLUDES ...]): the executable fuzz_NAME; its
# hand-written seeds live in fuzz/seeds/NAME/, the generated ones come from seed_corpus.sh.
function(fusemap_fuzz_target name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;INCLUDES" ${ARGN})
  add_executable(fuzz_${name} ${ARG_SOURCES})
  target_include_directories(fuzz_${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${ARG_INCLUDES})
  target_link_libraries(fuzz_${name} PRIVATE ${ARG_DEPS})
  fusemap_target_options(fuzz_${name})
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  add_dependencies(fusemap_fuzzers fuzz_${name})
endfunction()

set(src ${CMAKE_SOURCE_DIR})
fusemap_fuzz_target(g2o SOURCES fuzz_g2o.cpp DEPS fusemap::io)
fusemap_fuzz_target(tum SOURCES fuzz_tum.cpp DEPS fusemap::io)
fusemap_fuzz_target(kitti_poses SOURCES fuzz_kitti_poses.cpp DEPS fusemap::io)
fusemap_fuzz_target(kitti_timestamps SOURCES fuzz_kitti_timestamps.cpp DEPS fusemap::io)
fusemap_fuzz_target(oxts SOURCES fuzz_oxts.cpp DEPS fusemap::io)
fusemap_fuzz_target(euroc_imu SOURCES fuzz_euroc_imu.cpp DEPS fusemap::io)
fusemap_fuzz_target(euroc_gt SOURCES fuzz_euroc_gt.cpp DEPS fusemap::io)
fusemap_fuzz_target(pcd SOURCES fuzz_pcd.cpp DEPS fusemap::io)
fusemap_fuzz_target(ply SOURCES fuzz_ply.cpp DEPS fusemap::io)
fusemap_fuzz_target(velodyne SOURCES fuzz_velodyne.cpp DEPS fusemap::io)
fusemap_fuzz_target(bag_validate SOURCES fuzz_bag_validate.cpp INCLUDES ${src}/io/src
  DEPS fusemap::io)
fusemap_fuzz_target(bag_read SOURCES fuzz_bag_read.cpp DEPS fusemap::io)
fusemap_fuzz_target(scan_folder SOURCES fuzz_scan_folder.cpp DEPS fusemap::io)
fusemap_fuzz_target(kitti_sequence SOURCES fuzz_kitti_sequence.cpp DEPS fusemap::io)
fusemap_fuzz_target(rosbag2_metadata SOURCES fuzz_rosbag2_metadata.cpp INCLUDES ${src}/io/src
  DEPS fusemap::io)
# The ROS 2 decoders take the ROS 1 message structs (their headers come with fusemap_rosbag).
fusemap_fuzz_target(rosbag2_messages SOURCES fuzz_rosbag2_messages.cpp INCLUDES ${src}/io/src
  DEPS fusemap::io fusemap_rosbag)
fusemap_fuzz_target(pointcloud2 SOURCES fuzz_pointcloud2.cpp INCLUDES ${src}/io/src
  DEPS fusemap::io fusemap_rosbag)
fusemap_fuzz_target(rosbag2_bag SOURCES fuzz_rosbag2_bag.cpp
  INCLUDES ${src}/io/src ${src}/tests/io DEPS fusemap::io fusemap_rosbag SQLite::SQLite3)
fusemap_fuzz_target(pipeline_config SOURCES fuzz_pipeline_config.cpp ${src}/pipeline/src/config.cpp
  INCLUDES ${src}/pipeline/include ${src}/backend/include
  DEPS fusemap::preintegration yaml-cpp)
# clang (not GCC) warns about config.cpp's unused kInf constant.
target_compile_options(fuzz_pipeline_config PRIVATE -Wno-unused-const-variable)
fusemap_fuzz_target(sim_config SOURCES fuzz_sim_config.cpp ${src}/sim/src/sim_config.cpp
                                       ${src}/sim/src/sim_presets.cpp
  INCLUDES ${src}/sim/include DEPS fusemap::preintegration yaml-cpp)
fusemap_fuzz_target(imu_noise_yaml SOURCES fuzz_imu_noise_yaml.cpp INCLUDES ${src}/apps
  DEPS fusemap::io fusemap::preintegration yaml-cpp fmt::fmt nlohmann_json::nlohmann_json)

# Writes the small ROS bags of the seed corpus (a plain program, not a fuzz target).
add_executable(fuzz_make_seed_bag make_seed_bag.cpp)
target_link_libraries(fuzz_make_seed_bag PRIVATE fusemap_ros1_messages)
fusemap_target_options(fuzz_make_seed_bag)
add_dependencies(fusemap_fuzzers fuzz_make_seed_bag)
