# Recordings: the framing and file format (LevelDB-style reader/writer
# tests), and, end to end, real servers (in-process, and an umwelt-server
# process killed with SIGKILL) recording sessions that the `umwelt` tool
# replays, verifies and forks, and a Python reader that knows only the
# schema embedded in the file.
add_executable(record_test
  log_test.cc
  recording_test.cc
  reliability_test.cc
  ${PROJECT_SOURCE_DIR}/tests/client/test_support.cc)
target_link_libraries(record_test
  PRIVATE umwelt_record umwelt_service umwelt_client GTest::gtest_main
          umwelt_warnings)
umwelt_use_pch(record_test TEST)
target_compile_definitions(record_test PRIVATE
  UMWELT_CLI_PATH="$<TARGET_FILE:umwelt>"
  UMWELT_SERVER_PATH="$<TARGET_FILE:umwelt-server>"
  UMWELT_EL_PATH="$<TARGET_FILE:umwelt-el>"
  UMWELT_RL_PATH="$<TARGET_FILE:umwelt-rl>"
  READ_RECORDING_PY="${CMAKE_CURRENT_SOURCE_DIR}/read_recording.py"
  UMWELT_FUZZ_CORPUS="${PROJECT_SOURCE_DIR}/fuzz/corpus")
add_dependencies(record_test umwelt umwelt-server umwelt-el umwelt-rl)
gtest_discover_tests(record_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120)
