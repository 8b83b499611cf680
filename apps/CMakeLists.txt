# The fusemap CLI: main.cpp parses, each cmd_*.cpp runs one subcommand.
file(GLOB cmd_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cpp)
add_executable(fusemap main.cpp run_summary.cpp ${cmd_sources})
target_link_libraries(fusemap PRIVATE CLI11::CLI11 nlohmann_json::nlohmann_json fmt::fmt yaml-cpp)
foreach(layer core preintegration factors io sim eval backend frontend pipeline)
  if(TARGET fusemap_${layer})
    target_link_libraries(fusemap PRIVATE fusemap::${layer})
  endif()
endforeach()
fusemap_target_options(fusemap)

# report/fusemap_report.py goes into the binary as a C++ raw string, so `fusemap report` needs no
# source tree. Editing the script re-runs the configure step.
set(report_script ${CMAKE_SOURCE_DIR}/report/fusemap_report.py)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${report_script})
file(READ ${report_script} FUSEMAP_REPORT_SCRIPT)
set(FUSEMAP_REPORT_DELIM "fusemap_py")
string(FIND "${FUSEMAP_REPORT_SCRIPT}" ")${FUSEMAP_REPORT_DELIM}\"" delim_at)
if(NOT delim_at EQUAL -1)
  message(FATAL_ERROR "${report_script} contains the raw-string end )${FUSEMAP_REPORT_DELIM}\" "
                      "at offset ${delim_at}; change FUSEMAP_REPORT_DELIM in apps/CMakeLists.txt")
endif()
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/generated/fusemap_report_script.h
     CONTENT "// Generated from report/fusemap_report.py by apps/CMakeLists.txt; do not edit.
#pragma once
namespace fusemap::app {
inline constexpr const char* kFusemapReportScript = R\"@FUSEMAP_REPORT_DELIM@(@FUSEMAP_REPORT_SCRIPT@)@FUSEMAP_REPORT_DELIM@\";
}  // namespace fusemap::app
" @ONLY)
target_sources(fusemap PRIVATE html_report.cpp)
target_include_directories(fusemap PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
