# Precompiled headers: the third-party and generated headers that nearly
# every translation unit of the service, the clients and the tests reads
# (protobuf, gRPC, Abseil, the umwelt.v1 messages and stubs; GoogleTest for
# the tests). Each is compiled once, in umwelt_pch and umwelt_pch_test, and
# reused by every target that asks for it with umwelt_use_pch(TARGET) or
# umwelt_use_pch(TARGET TEST). The world core and the agent libraries,
# which read none of these, do without.
set(UMWELT_PCH_HEADERS
  <algorithm> <functional> <memory> <optional> <string> <vector>
  <absl/status/status.h> <absl/status/statusor.h> <absl/strings/str_cat.h>
  <absl/strings/str_format.h> <absl/synchronization/mutex.h>
  <absl/time/time.h>
  <google/protobuf/message.h>
  <grpcpp/grpcpp.h>
  # Through the include path, not by their absolute path: the generated
  # header that includes all of these then reads the same in every clone,
  # so ccache (CCACHE_BASEDIR) can hit on the precompiled header, and so on
  # everything compiled with it, in a clone at another path. (ccache keys
  # that compile on the precompiled header it replaces, when one is there:
  # what fresh build folders, such as CI's clones, compile is shared; an
  # incremental rebuild's is not.)
  <umwelt/v1/umwelt.grpc.pb.h>
  <umwelt/v1/recording.grpc.pb.h>)

# Defines umwelt_pch (and umwelt_pch_test when the tests are built); called
# once umwelt_proto exists.
function(umwelt_add_pch_targets)
  if(NOT UMWELT_PCH)
    return()
  endif()
  set(libs umwelt_proto umwelt_warnings absl::status absl::statusor
      absl::strings absl::str_format absl::synchronization absl::time)
  # Written once: a new time stamp would rebuild it on every configure.
  file(CONFIGURE OUTPUT ${PROJECT_BINARY_DIR}/umwelt_pch.cc CONTENT "")
  add_library(umwelt_pch STATIC ${PROJECT_BINARY_DIR}/umwelt_pch.cc)
  target_link_libraries(umwelt_pch PRIVATE ${libs})
  target_precompile_headers(umwelt_pch PRIVATE ${UMWELT_PCH_HEADERS})
  if(UMWELT_BUILD_TESTS)
    add_library(umwelt_pch_test STATIC ${PROJECT_BINARY_DIR}/umwelt_pch.cc)
    target_link_libraries(umwelt_pch_test PRIVATE ${libs} GTest::gtest
                          GTest::gmock)
    target_precompile_headers(umwelt_pch_test PRIVATE ${UMWELT_PCH_HEADERS}
                              <gtest/gtest.h> <gmock/gmock.h>)
  endif()
endfunction()

# umwelt_use_pch(TARGET [TEST]): TARGET reuses the precompiled headers.
function(umwelt_use_pch target)
  if(NOT UMWELT_PCH)
    return()
  endif()
  if("TEST" IN_LIST ARGN)
    target_precompile_headers(${target} REUSE_FROM umwelt_pch_test)
  else()
    target_precompile_headers(${target} REUSE_FROM umwelt_pch)
  endif()
endfunction()
