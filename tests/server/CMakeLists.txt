add_executable(server_test annotation_test.cc body_kind_test.cc config_test.cc session_test.cc
  tick_history_test.cc server_test.cc)
target_link_libraries(server_test PRIVATE umwelt_service GTest::gtest_main umwelt_warnings)
umwelt_use_pch(server_test TEST)
add_dependencies(server_test umwelt-server)
gtest_discover_tests(server_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120)

# A generic gRPC client through reflection (buf, installed by deploy/install-deps.sh).
find_program(BUF_PROGRAM buf HINTS ${PROJECT_SOURCE_DIR}/deploy/tools/node_modules/.bin NO_DEFAULT_PATH)
if(BUF_PROGRAM)
  add_test(NAME ServerReflection.BufCurlListsAndCalls
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/reflection_test.sh $<TARGET_FILE:umwelt-server> ${BUF_PROGRAM})
  set_tests_properties(ServerReflection.BufCurlListsAndCalls PROPERTIES TIMEOUT 60)
else()
  message(WARNING "buf not found: run deploy/install-deps.sh; the reflection test is not registered")
endif()
