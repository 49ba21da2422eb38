# The world core's tests: one binary, registered with CTest.
add_executable(world_test
  rng_test.cc
  maze_test.cc
  world_test.cc
  conformance_test.cc
  golden_test.cc)
target_link_libraries(world_test
  PRIVATE umwelt_world absl::str_format GTest::gtest_main umwelt_warnings)
# The independent Python reference behind the RNG and maze goldens.
gtest_discover_tests(world_test DISCOVERY_TIMEOUT 60)
