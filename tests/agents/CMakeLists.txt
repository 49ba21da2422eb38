# The agents as gRPC clients: the harness, both agents against a real server
# on 127.0.0.1:0 (resumption, determinism over gRPC and in process, a mixed
# lockstep session), the paper's behavioural claims over 15 seeds, and the
# umwelt-el / umwelt-rl binaries run as subprocesses.
add_executable(agents_test
  harness_test.cc
  play_test.cc
  behaviour_test.cc
  cli_test.cc
  in_process.cc
  test_support.cc)
target_link_libraries(agents_test
  PRIVATE umwelt_harness umwelt_el umwelt_rl umwelt_service GTest::gtest_main
          umwelt_warnings)
umwelt_use_pch(agents_test TEST)
target_include_directories(agents_test PRIVATE ${PROJECT_SOURCE_DIR})
add_dependencies(agents_test umwelt-el umwelt-rl)
# The 15-seed claims of BehaviourTest play 45 full trials over gRPC: about
# 10 s in a release build but 40 s under ASan, so they carry the label
# "claims" (`ctest -LE claims` leaves them out).
gtest_discover_tests(agents_test
  TEST_PREFIX "agents."
  TEST_FILTER "-BehaviourTest.*"
  DISCOVERY_TIMEOUT 60
  PROPERTIES TIMEOUT 120)
gtest_discover_tests(agents_test
  TEST_PREFIX "agents."
  TEST_FILTER "BehaviourTest.*"
  DISCOVERY_TIMEOUT 60
  PROPERTIES TIMEOUT 300 LABELS claims)
