# The `umwelt` command-line tool.
#
# umwelt_client holds the pieces other tools reuse (a later `umwelt replay`
# shows recorded ticks with the same WorldView and renderer): the channel
# and the connect-time check, session config files, the watcher's view of
# a world, its text rendering, and the tick display. The executable adds
# the command line.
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

add_subdirectory(sweep)

add_executable(umwelt main.cc commands.cc recording_commands.cc)
target_compile_definitions(umwelt PRIVATE UMWELT_VERSION="${PROJECT_VERSION}")
target_link_libraries(umwelt
  PRIVATE umwelt_client umwelt_sweep umwelt_record umwelt_wire CLI11::CLI11
          umwelt_warnings)
