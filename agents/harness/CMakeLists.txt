# The client harness both agent binaries share: connecting and checking the
# server, creating or joining a session, the experiment loop with resumption
# after broken connections, metrics, console output, the shared command
# line, and an in-process driver (straight to a service::Session) for tests.
# Channels, session config files and maze drawing are umwelt_client's
# (which does not depend on the harness).
# The policies that adapt the EL and RL agent libraries live here too, so
# that tests can run them without the binaries.
add_library(umwelt_harness STATIC
  cli.cc
  config_file.cc
  connection.cc
  console.cc
  grpc_link.cc
  in_process.cc
  metrics.cc
  play.cc
  policies.cc
  run.cc)
target_include_directories(umwelt_harness PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(umwelt_harness
  PUBLIC umwelt_client umwelt_el umwelt_rl umwelt_service umwelt_wire umwelt_proto
         gRPC::grpc++ protobuf::libprotobuf CLI11::CLI11 absl::status
         absl::statusor absl::strings absl::str_format absl::synchronization
         absl::time spdlog::spdlog
  PRIVATE umwelt_warnings)
