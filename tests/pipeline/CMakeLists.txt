fusemap_test(test_pipeline_config_keys SOURCES config_fuzz_regression_test.cpp
  DEPS fusemap::pipeline)
fusemap_test(test_pipeline
  SOURCES pipeline_config_test.cpp pipeline_run_test.cpp
  DEPS fusemap::pipeline fusemap::sim fusemap::io)
if(TARGET test_pipeline)
  target_compile_definitions(test_pipeline PRIVATE FUSEMAP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endif()
