add_executable(el_test el_test.cc)
target_link_libraries(el_test PRIVATE umwelt_el GTest::gtest_main umwelt_warnings)
gtest_discover_tests(el_test)
