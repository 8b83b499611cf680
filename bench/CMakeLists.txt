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
fusemap_bench(posegraph_bench SOURCES posegraph_bench.cpp DEPS fusemap::backend)
fusemap_bench(keyframe_graph_bench SOURCES keyframe_graph_bench.cpp DEPS fusemap::backend)
fusemap_bench(frontend_bench SOURCES frontend_bench.cpp DEPS fusemap::frontend fusemap::io fusemap::sim)
fusemap_bench(husky_bench SOURCES husky_bench.cpp DEPS fusemap::pipeline fusemap::io fusemap_rosbag)

add_subdirectory(scale)
