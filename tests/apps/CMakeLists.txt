# The fusemap command line on bad input: every case ends with one line on stderr and exit code 2
# (never a hang, a crash, an internal error or a result holding NaN).
if(TARGET fusemap)
  fusemap_test(test_cli_bad_input SOURCES cli_bad_input_test.cpp DEPS fusemap::io fusemap_rosbag)
  if(TARGET test_cli_bad_input)
    add_dependencies(test_cli_bad_input fusemap)
    target_compile_definitions(test_cli_bad_input PRIVATE FUSEMAP_CLI="$<TARGET_FILE:fusemap>")
  endif()
endif()
