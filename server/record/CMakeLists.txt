# Recording files: the framing (LevelDB's log format, CRC-32C), the
# preamble, header and entries, and re-simulation from the input log. No
# threads; the server's recorder (server/service) and the umwelt tool use
# it, and so do the tests and the fuzz target.
add_library(umwelt_record STATIC
  crc32c.cc file.cc log_writer.cc log_reader.cc recording.cc resimulator.cc)
target_include_directories(umwelt_record PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(umwelt_record
  PUBLIC umwelt_wire umwelt_world umwelt_proto protobuf::libprotobuf
         absl::status absl::statusor absl::strings absl::str_format
  PRIVATE umwelt_warnings)
umwelt_use_pch(umwelt_record)
