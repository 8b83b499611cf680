fusemap_test(test_report SOURCES report_test.cpp DEPS fusemap::io fusemap::pipeline)
# GCC 12 with -fsanitize=address at -O2 reports -Wmaybe-uninitialized inside libstdc++'s <regex>
# (std::function moved in the NFA's states), not in this file; the warning is a false positive.
if(FUSEMAP_SANITIZE AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(test_report PRIVATE -Wno-maybe-uninitialized)
endif()
