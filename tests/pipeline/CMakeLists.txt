fusemap_test(test_pipeline_config_keys SOURCES config_fuzz_regression_test.cpp
  DEPS fusemap::pipeline)
fusemap_test(test_pipeline
  SOURCES pipeline_config_test.cpp pipeline_run_test.cpp scan_check_test.cpp run_outputs_test.cpp
          keyframe_slices_test.cpp lidar_prior_spread_test.cpp
  DEPS fusemap::pipeline fusemap::sim fusemap::io)
if(TARGET test_pipeline)
  target_compile_definitions(test_pipeline PRIVATE FUSEMAP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  target_include_directories(test_pipeline PRIVATE ${CMAKE_SOURCE_DIR}/pipeline/src)
endif()
fusemap_test(test_pipeline_inputs SOURCES scan_folder_run_test.cpp
  DEPS fusemap::pipeline fusemap::io)
fusemap_test(test_pipeline_bag SOURCES pipeline_bag_test.cpp
  DEPS fusemap::pipeline fusemap::sim fusemap::io fusemap_ros1_messages)
if(TARGET test_pipeline_bag)
  target_include_directories(test_pipeline_bag PRIVATE ${CMAKE_SOURCE_DIR}/io/src)
endif()
fusemap_test(test_pipeline_reference_inputs SOURCES reference_inputs_test.cpp
  DEPS fusemap::pipeline fusemap::sim fusemap::io)
fusemap_test(test_pipeline_consistency SOURCES noise_consistency_run_test.cpp
  DEPS fusemap::pipeline fusemap::sim fusemap::io)
fusemap_test(test_husky_gnss_correlation SOURCES husky_gnss_correlation_test.cpp
  DEPS fusemap::pipeline)
