fusemap_test(test_report SOURCES report_test.cpp DEPS fusemap::io fusemap::pipeline)
