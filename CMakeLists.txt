cmake_minimum_required(VERSION 3.20)
project(fusemap VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# Default build type only when none is given (single-config generators).
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(FUSEMAP_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(FUSEMAP_NATIVE "Opt in to -march=native (Eigen alignment flags added to match Debian's Ceres)" OFF)
option(FUSEMAP_BUILD_TESTS "Build the GoogleTest suite" ON)
option(FUSEMAP_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(FUSEMAP_FUZZ "Instrument fusemap for libFuzzer and add the fuzz/ targets (clang only)" OFF)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(FusemapOptions)
include(FusemapDependencies)

# The real data sets live beside the repository (../shared/data); tests skip where it is absent.
set(FUSEMAP_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared/data" CACHE PATH "Folder with the real data sets")

add_subdirectory(core)
add_subdirectory(preintegration)
add_subdirectory(factors)
# Layers above the math core; a developer may build a subset with -DFUSEMAP_LAYERS="io;eval".
set(FUSEMAP_LAYERS "io;sim;eval;backend;frontend;pipeline" CACHE STRING "Optional layers to build")
foreach(layer ${FUSEMAP_LAYERS})
  # A layer joins the build once it has a CMakeLists.txt and at least one source file.
  file(GLOB layer_sources ${CMAKE_CURRENT_SOURCE_DIR}/${layer}/src/*.cpp)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${layer}/CMakeLists.txt AND layer_sources)
    add_subdirectory(${layer})
  endif()
endforeach()
add_subdirectory(apps)
if((FUSEMAP_BUILD_TESTS OR FUSEMAP_BUILD_BENCH) AND TARGET fusemap::backend)
  add_subdirectory(testing)
endif()

# The ROS 1 message builders that the bag tests, the fuzz seed bags and the bag benchmark share
# (header only, no test framework).
if(TARGET fusemap_rosbag)
  add_library(fusemap_ros1_messages INTERFACE)
  target_include_directories(fusemap_ros1_messages INTERFACE
    ${CMAKE_CURRENT_SOURCE_DIR}/tests/support)
  target_link_libraries(fusemap_ros1_messages INTERFACE fusemap_rosbag fusemap::core)
endif()

if(FUSEMAP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(FUSEMAP_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(FUSEMAP_FUZZ)
  add_subdirectory(fuzz)
endif()
