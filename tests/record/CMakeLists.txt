# Recordings: the framing and file format (LevelDB-style reader/writer
# tests), and, end to end, real servers (in-process, and an umwelt-server
# process killed with SIGKILL) recording sessions that the `umwelt` tool
# replays, verifies and forks, and a Python reader that knows only the
# schema embedded in the file; annotations from the agent to every reader,
# and `umwelt trace` of the recordings (its known one and expected CSV in
# trace/).
add_executable(record_test
  annotation_test.cc
  log_test.cc
  recording_test.cc
  reliability_test.cc
  trace_test.cc
  ${PROJECT_SOURCE_DIR}/tests/client/test_support.cc)
target_link_libraries(record_test
  PRIVATE umwelt_record umwelt_service umwelt_client GTest::gtest_main
          umwelt_warnings)
umwelt_use_pch(record_test TEST)
add_dependencies(record_test umwelt umwelt-server umwelt-el umwelt-rl)
gtest_discover_tests(record_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120)
