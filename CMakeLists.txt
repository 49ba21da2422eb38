cmake_minimum_required(VERSION 3.25)
project(umwelt VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

# ccache, told that precompiled headers are fine to cache (their
# timestamps and the macros defined before them do not change the result).
find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER
      env CCACHE_SLOPPINESS=pch_defines,time_macros,include_file_mtime,include_file_ctime
      ${CCACHE_PROGRAM})
endif()

# Every program in one place: build/bin/umwelt, build/bin/umwelt-server, …
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

option(UMWELT_SANITIZE "Build with -fsanitize=address,undefined" OFF)
option(UMWELT_BUILD_TESTS "Build the tests" ON)
option(UMWELT_BUILD_BENCH "Build the benchmarks" ON)
option(UMWELT_TSAN "Build with -fsanitize=thread (clang; the tsan preset)" OFF)
option(UMWELT_FUZZ "Build the libFuzzer targets (clang only; deploy/fuzz.sh)" OFF)
option(UMWELT_PCH "Precompile the heavy third-party headers" ON)

# Warnings for the project's own targets (generated code is exempt).
add_library(umwelt_warnings INTERFACE)
target_compile_options(umwelt_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wno-missing-field-initializers -Werror=unused-result)
# The invariant checks (world/check.h) are on in debug builds and in the
# sanitizer and fuzzing builds.
if(UMWELT_SANITIZE OR UMWELT_TSAN OR UMWELT_FUZZ)
  add_compile_definitions(UMWELT_CHECKS=1)
endif()
if(UMWELT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(UMWELT_TSAN)
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
  # Instrumented programs start slowly: list their tests when CTest runs,
  # not at build time (where DISCOVERY_TIMEOUT would fail the build).
  set(CMAKE_GTEST_DISCOVER_TESTS_DISCOVERY_MODE PRE_TEST)
endif()
if(UMWELT_FUZZ)
  # Coverage and ASan in every library the fuzz targets link.
  add_compile_options(-fsanitize=fuzzer-no-link,address -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address)
endif()

find_package(Threads REQUIRED)
find_package(Protobuf REQUIRED)
find_package(absl CONFIG REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_package(spdlog CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)

# The protocol this build speaks (proto/umwelt/v1) and its revision; with
# PROJECT_VERSION they make the generated umwelt/version.h.
set(UMWELT_PROTOCOL "umwelt.v1")
set(UMWELT_PROTOCOL_REVISION 3)

# Under TSan every program links, first, the library that shows abseil's
# (uninstrumented) locks to TSan (cmake/tsan_absl.cc).
if(UMWELT_TSAN)
  add_library(umwelt_tsan_absl SHARED cmake/tsan_absl.cc)
  target_link_libraries(umwelt_tsan_absl PRIVATE absl::synchronization ${CMAKE_DL_LIBS})
  set_target_properties(umwelt_tsan_absl PROPERTIES
    LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
  link_libraries(umwelt_tsan_absl)
endif()

# Before any add_subdirectory: tests are registered in agents/ as well.
if(UMWELT_BUILD_TESTS)
  find_package(GTest CONFIG REQUIRED)
  enable_testing()
  include(GoogleTest)
endif()

# Folders in dependency order (docs/architecture.md); an include never
# points up this list (deploy/check-layers.sh).
include(cmake/pch.cmake)
add_subdirectory(proto)
add_subdirectory(world)
add_subdirectory(wire)
add_subdirectory(server)
add_subdirectory(client)
add_subdirectory(agents)
add_subdirectory(experiments)
add_subdirectory(tools)
if(UMWELT_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(UMWELT_FUZZ)
  add_subdirectory(fuzz)
endif()
