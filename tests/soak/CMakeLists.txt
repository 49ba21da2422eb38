# umwelt-soak: the soak and load test (not a CTest test: it loads the whole
# machine for a minute or more). deploy/run-tests.sh runs the short form
# (60 s); deploy/soak.sh the long form (30 min) on demand.
add_executable(umwelt-soak soak.cc)
target_link_libraries(umwelt-soak PRIVATE umwelt_record umwelt_proto CLI11::CLI11 umwelt_warnings)
umwelt_use_pch(umwelt-soak)
add_dependencies(umwelt-soak umwelt-server)

# The fault-injection tests, and the agent they kill.
add_executable(umwelt-fault-agent fault_agent.cc)
target_link_libraries(umwelt-fault-agent PRIVATE umwelt_proto CLI11::CLI11 umwelt_warnings)
umwelt_use_pch(umwelt-fault-agent)

add_executable(fault_test
  fault_test.cc
  ${PROJECT_SOURCE_DIR}/tests/client/test_support.cc)
target_link_libraries(fault_test
  PRIVATE umwelt_record umwelt_service umwelt_client GTest::gtest_main
          umwelt_warnings)
umwelt_use_pch(fault_test TEST)
add_dependencies(fault_test umwelt umwelt-server umwelt-el umwelt-rl umwelt-fault-agent)
gtest_discover_tests(fault_test TEST_PREFIX "fault." DISCOVERY_TIMEOUT 60
                     PROPERTIES TIMEOUT 180)
