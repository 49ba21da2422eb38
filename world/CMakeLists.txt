# The world core: pure library, no I/O (maze, rules, food schedule, RNG, hash).
add_library(umwelt_world STATIC rng.cc maze.cc world.cc)
target_include_directories(umwelt_world PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(umwelt_world
  PUBLIC absl::inlined_vector absl::status absl::statusor absl::span absl::strings
  PRIVATE umwelt_warnings)
