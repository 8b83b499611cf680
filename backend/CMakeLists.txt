# The back end: graph bookkeeping, the Ceres problem, fusemap's own sparse Levenberg-Marquardt
# solver (CHOLMOD from libsuitesparse-dev, or Eigen), solve reports, marginals and g2o files.
find_path(FUSEMAP_CHOLMOD_INCLUDE_DIR suitesparse/cholmod.h REQUIRED)
find_library(FUSEMAP_CHOLMOD_LIBRARY cholmod REQUIRED)
find_library(FUSEMAP_AMD_LIBRARY amd REQUIRED)
file(GLOB backend_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
fusemap_library(backend
  SOURCES ${backend_sources}
  DEPS fusemap::core fusemap::preintegration fusemap::factors Ceres::ceres nlohmann_json::nlohmann_json)
target_include_directories(fusemap_backend SYSTEM PRIVATE ${FUSEMAP_CHOLMOD_INCLUDE_DIR})
target_link_libraries(fusemap_backend PRIVATE ${FUSEMAP_CHOLMOD_LIBRARY} ${FUSEMAP_AMD_LIBRARY})
