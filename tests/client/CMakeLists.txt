# The umwelt command-line tool: its library (config files, the world view,
# rendering, the tick display, connecting) and, end to end, the `umwelt`
# binary run as a subprocess against a real in-process server.
add_executable(client_test
  config_file_test.cc
  connection_test.cc
  world_view_test.cc
  render_test.cc
  tick_display_test.cc
  cli_test.cc
  test_support.cc)
target_link_libraries(client_test
  PRIVATE umwelt_client umwelt_service GTest::gtest_main GTest::gmock
          umwelt_warnings)
umwelt_use_pch(client_test TEST)
add_dependencies(client_test umwelt)
gtest_discover_tests(client_test DISCOVERY_TIMEOUT 60)
