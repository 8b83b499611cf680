# Code that tests and benchmarks share and no fusemap library or app links: the closed-form
# simulated drive of the key-frame graph (built with the tests or the benchmarks).
fusemap_library(simulated_drive
  SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/simulated_drive.cpp
  DEPS fusemap::backend)
