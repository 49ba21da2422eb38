# Experiments: sweep specs, the CSV files and merging, the claims; sweeps
# run for real on embedded and given servers with built-in and external
# agents; and `umwelt sweep|merge|reproduce` run as a user runs them.
add_executable(experiments_test
  spec_test.cc
  results_test.cc
  runner_test.cc
  traps_test.cc
  trap_traces_test.cc
  ../agents/test_support.cc)
target_link_libraries(experiments_test
  PRIVATE umwelt_experiments umwelt_record GTest::gtest_main GTest::gmock umwelt_warnings)
umwelt_use_pch(experiments_test TEST)
add_dependencies(experiments_test umwelt-el umwelt_python_stubs)
gtest_discover_tests(experiments_test
  TEST_PREFIX "experiments."
  DISCOVERY_TIMEOUT 60
  PROPERTIES TIMEOUT 300)

add_executable(experiments_cli_test
  cli_test.cc
  factorial_cli_test.cc
  ../client/test_support.cc)
target_link_libraries(experiments_cli_test
  PRIVATE umwelt_client umwelt_service GTest::gtest_main GTest::gmock
          umwelt_warnings)
umwelt_use_pch(experiments_cli_test TEST)
add_dependencies(experiments_cli_test umwelt)
gtest_discover_tests(experiments_cli_test
  TEST_PREFIX "experiments."
  DISCOVERY_TIMEOUT 60
  PROPERTIES TIMEOUT 900)
