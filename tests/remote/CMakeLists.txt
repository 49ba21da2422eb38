# Remote use: TLS end to end (certificates made at test time by
# make_pki.sh with openssl), access tokens, every server limit, the
# maximum connection age, the drain on SIGTERM; and, in netns_test.sh, an
# EL and an RL agent in one network namespace playing through TLS against
# a server in another.
add_executable(remote_test support.cc tls_test.cc access_test.cc limits_test.cc
  shutdown_test.cc
  ${PROJECT_SOURCE_DIR}/tests/agents/test_support.cc)
target_link_libraries(remote_test
  PRIVATE umwelt_harness umwelt_client umwelt_service
          GTest::gtest_main GTest::gmock umwelt_warnings)
umwelt_use_pch(remote_test TEST)
add_dependencies(remote_test umwelt-server umwelt umwelt-el umwelt-rl umwelt_python_stubs)
gtest_discover_tests(remote_test
  TEST_PREFIX "remote."
  DISCOVERY_TIMEOUT 60
  PROPERTIES TIMEOUT 120)

# Needs root (ip netns); exits 77 (skipped) with the reason where the
# namespaces cannot be made.
add_test(NAME remote.NetnsTest.ElAndRlAgentsPlayFromAnotherHostOverTls
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/netns_test.sh
    $<TARGET_FILE:umwelt-server> $<TARGET_FILE:umwelt>
    $<TARGET_FILE:umwelt-el> $<TARGET_FILE:umwelt-rl>
    ${CMAKE_CURRENT_SOURCE_DIR}/make_pki.sh)
set_tests_properties(remote.NetnsTest.ElAndRlAgentsPlayFromAnotherHostOverTls
  PROPERTIES TIMEOUT 120 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
