fusemap_test(test_pipeline
  SOURCES pipeline_config_test.cpp pipeline_run_test.cpp scan_check_test.cpp run_outputs_test.cpp
  DEPS fusemap::pipeline fusemap::sim fusemap::io)
if(TARGET test_pipeline)
  target_compile_definitions(test_pipeline PRIVATE FUSEMAP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endif()
