# libFuzzer targets, one per parser of outside input (deploy/fuzz.sh builds
# them with clang-14 in build-fuzz and runs each over its corpus in
# fuzz/corpus* for a bounded time):
#   recording_fuzz          recording files (fuzz/corpus)
#   maze_fuzz               the maze text format (fuzz/corpus-maze)
#   config_fuzz             session configs, text and JSON (fuzz/corpus-config)
#   sweep_spec_fuzz         sweep specs (fuzz/corpus-sweep)
#   experiment_stream_fuzz  ExperimentStream requests to a session
#                           (fuzz/corpus-experiments)
function(umwelt_fuzz_target name)
  add_executable(${name} ${name}.cc)
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address)
endfunction()
umwelt_fuzz_target(recording_fuzz umwelt_record)
umwelt_fuzz_target(maze_fuzz umwelt_world absl::status)
umwelt_fuzz_target(config_fuzz umwelt_client umwelt_wire)
umwelt_fuzz_target(sweep_spec_fuzz umwelt_experiments)
umwelt_fuzz_target(experiment_stream_fuzz umwelt_service umwelt_wire)
