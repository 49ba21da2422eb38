# Recordings: the framing and file format (LevelDB-style reader/writer
# tests), and, end to end, a real umwelt-server recording sessions that the
# `umwelt` tool replays, verifies and forks.
add_executable(record_test log_test.cc)
target_link_libraries(record_test PRIVATE umwelt_record GTest::gtest_main umwelt_warnings)
gtest_discover_tests(record_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120)
