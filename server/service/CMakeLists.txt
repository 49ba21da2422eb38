# Sessions, their clock, the gRPC services and the embeddable server.
add_library(umwelt_service STATIC timers.cc gate.cc session.cc recorder.cc registry.cc service.cc
  recording_service.cc server.cc)
target_link_libraries(umwelt_service
  PUBLIC umwelt_wire umwelt_record umwelt_proto gRPC::grpc++ gRPC::grpc++_reflection
         absl::synchronization absl::time absl::flat_hash_map spdlog::spdlog
  PRIVATE umwelt_warnings)
