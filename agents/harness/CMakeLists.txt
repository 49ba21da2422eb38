# The client harness both agent binaries share: creating or joining a
# session, the experiment loop with resumption after broken connections,
# metrics, console output, and the shared command line; the policies that
# adapt the EL and RL agent libraries. It speaks to servers only through
# the client library: no server code (tools/embedded gives the agent
# binaries their --embedded server).
add_library(umwelt_harness STATIC
  cli.cc
  console.cc
  experiment_stream.cc
  grpc_link.cc
  metrics.cc
  play.cc
  policies.cc
  run.cc)
target_include_directories(umwelt_harness PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(umwelt_harness
  PUBLIC umwelt_client umwelt_el umwelt_rl umwelt_wire umwelt_proto
         gRPC::grpc++ protobuf::libprotobuf CLI11::CLI11 absl::status
         absl::statusor absl::strings absl::str_format absl::synchronization
         absl::time spdlog::spdlog
  PRIVATE umwelt_warnings)
umwelt_use_pch(umwelt_harness)
