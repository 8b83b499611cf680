# Benchmarks: Google Benchmark programs and bench commands, run by `make bench` (never by
# `make test`).
function(fusemap_bench name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  fusemap_first_missing(missing ${ARG_DEPS})
  if(missing)
    message(STATUS "fusemap: skipping benchmark ${name}: ${missing} is not built")
    return()
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} benchmark::benchmark)
  target_compile_definitions(${name} PRIVATE FUSEMAP_DATA_DIR="${FUSEMAP_DATA_DIR}")
  fusemap_target_options(${name})
endfunction()

fusemap_bench(imu_bench SOURCES imu_bench.cpp DEPS fusemap::preintegration fusemap::factors)
fusemap_bench(sim_bench SOURCES sim_bench.cpp DEPS fusemap::sim TBB::tbb)
fusemap_bench(posegraph_bench SOURCES posegraph_bench.cpp DEPS fusemap::backend fusemap::io)
fusemap_bench(noisy_posegraph SOURCES noisy_posegraph.cpp DEPS fusemap::backend fusemap::io)
fusemap_bench(outlier_bench SOURCES outlier_bench.cpp DEPS fusemap::backend fusemap::io fusemap::simulated_drive)
fusemap_bench(keyframe_graph_bench SOURCES keyframe_graph_bench.cpp
  DEPS fusemap::backend fusemap::simulated_drive)
fusemap_bench(frontend_bench SOURCES frontend_bench.cpp DEPS fusemap::frontend fusemap::io fusemap::sim)
fusemap_bench(husky_bench SOURCES husky_bench.cpp husky_checks.cpp DEPS fusemap::pipeline fusemap::io fusemap_rosbag)
# Writes its bags with the tests' ROS 1 message builders and ROS 2 bag writer.
fusemap_bench(rosbag2_stream_bench SOURCES rosbag2_stream_bench.cpp
  DEPS fusemap::io fusemap_ros1_messages SQLite::SQLite3)
if(TARGET rosbag2_stream_bench)
  target_include_directories(rosbag2_stream_bench PRIVATE ${CMAKE_SOURCE_DIR}/tests/io)
endif()
fusemap_bench(scan_folder_bench SOURCES scan_folder_bench.cpp DEPS fusemap::io)

add_subdirectory(scale)

# The front end and the pipeline's back end on a folder of real key-frame scans with a peer's
# poses (the Livox and Ouster sets of the data folder); reaches into the pipeline's session.
fusemap_bench(real_sequence_bench SOURCES real_sequence_bench.cpp
  DEPS fusemap::pipeline fusemap::frontend fusemap::io fusemap::eval)
if(TARGET real_sequence_bench)
  target_include_directories(real_sequence_bench PRIVATE ${PROJECT_SOURCE_DIR}/pipeline/src)
endif()

# PCL's NDT and GICP beside fusemap's registration: not part of the default build (PCL is an
# optional 1.3 GB install: FUSEMAP_WITH_PCL=1 scripts/install-deps.sh), built only when asked
# for and PCL is found. bench/pcl/run.sh installs, configures and runs it.
option(FUSEMAP_PCL_BENCH "Build pcl_bench when PCL is found" OFF)
if(FUSEMAP_PCL_BENCH)
  find_package(PCL QUIET COMPONENTS common filters registration)
  if(PCL_FOUND)
    fusemap_bench(pcl_bench SOURCES pcl_bench.cpp DEPS fusemap::frontend fusemap::io)
    if(TARGET pcl_bench)
      target_include_directories(pcl_bench SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
      target_link_libraries(pcl_bench PRIVATE ${PCL_LIBRARIES})
      # GCC 12 reports false positives inside PCL's and Eigen's templates in this file only.
      set_source_files_properties(pcl_bench.cpp PROPERTIES COMPILE_OPTIONS
                                  "-Wno-array-bounds;-Wno-maybe-uninitialized")
    endif()
  else()
    message(STATUS "fusemap: skipping pcl_bench: PCL not found "
                   "(FUSEMAP_WITH_PCL=1 scripts/install-deps.sh)")
  endif()
endif()
