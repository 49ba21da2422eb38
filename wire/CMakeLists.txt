# Between the world core and the wire: conversions to and from umwelt.v1,
# session config resolution (defaults, validation, limits), status mapping,
# the checks of TLS PEM files shared by the server and the clients, and how
# programs catch SIGINT and SIGTERM.
find_package(OpenSSL REQUIRED)
add_library(umwelt_wire STATIC annotation.cc body_kind.cc convert.cc config.cc keyframe.cc signals.cc
  status.cc tls.cc token_file.cc)
target_link_libraries(umwelt_wire
  PUBLIC umwelt_world umwelt_proto absl::status absl::statusor absl::strings
  PRIVATE OpenSSL::Crypto umwelt_warnings)
umwelt_use_pch(umwelt_wire)
