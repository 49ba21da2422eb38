add_executable(rl_test rl_test.cc)
target_link_libraries(rl_test PRIVATE umwelt_rl GTest::gtest_main umwelt_warnings)
gtest_discover_tests(rl_test)
