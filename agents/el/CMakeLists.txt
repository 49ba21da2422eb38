# The enactive learning agent's logic: a library with no gRPC and no I/O.
add_library(umwelt_el STATIC valences.cc memory.cc agent.cc)
target_include_directories(umwelt_el PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(umwelt_el
  PUBLIC umwelt_world absl::flat_hash_map absl::span absl::status
         absl::statusor absl::strings
  PRIVATE umwelt_warnings)
