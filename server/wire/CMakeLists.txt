# Between the world core and the wire: conversions to and from umwelt.v1,
# session config resolution (defaults, validation, limits), status mapping.
add_library(umwelt_wire STATIC convert.cc config.cc status.cc)
target_link_libraries(umwelt_wire
  PUBLIC umwelt_world umwelt_proto absl::status absl::statusor absl::strings
  PRIVATE umwelt_warnings)
