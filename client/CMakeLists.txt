# The client library every Umwelt client shares (the agents' harness, the
# experiment runner, the umwelt tool): the connection with one typed method
# per RPC, the flags of a connection, session config files, the watcher's
# view of a world, its text rendering, the tick display, and the exit codes.
add_library(umwelt_client STATIC
  connection.cc
  config_file.cc
  world_view.cc
  render.cc
  describe.cc
  tick_display.cc)
target_include_directories(umwelt_client PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(umwelt_client
  PUBLIC umwelt_proto umwelt_world gRPC::grpc++ protobuf::libprotobuf
         absl::status absl::statusor absl::strings absl::str_format
         absl::synchronization absl::time CLI11::CLI11
  PRIVATE umwelt_wire Threads::Threads umwelt_warnings)
umwelt_use_pch(umwelt_client)

# The Python package `umwelt` (a client from proto/ alone, no C++).
add_subdirectory(python)
