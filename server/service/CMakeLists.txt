# Sessions (the tick state machine, its messages, the tick feed of its
# watchers), their clock, the gRPC services and their stream reactors, the
# recorder, and the embeddable server.
add_library(umwelt_service STATIC
  timers.cc gate.cc tick_history.cc tick_feed.cc session.cc session_proto.cc recorder.cc
  registry.cc server_service.cc session_service.cc agent_service.cc
  tick_stream_reactor.cc experiment_stream_reactor.cc recording_service.cc
  server.cc)
target_link_libraries(umwelt_service
  PUBLIC umwelt_wire umwelt_record umwelt_proto gRPC::grpc++ gRPC::grpc++_reflection
         absl::synchronization absl::time absl::flat_hash_map absl::flat_hash_set spdlog::spdlog
  PRIVATE umwelt_warnings)
umwelt_use_pch(umwelt_service)
