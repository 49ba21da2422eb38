# Experiments: sweep specs, the trial runner (trials as sessions on an
# embedded or remote server, agents as gRPC clients or external programs),
# the CSV files, merging shards, and `umwelt reproduce`'s report.
add_library(umwelt_experiments STATIC
  agent_command.cc
  agent_kinds.cc
  batch_driver.cc
  claims.cc
  factorial.cc
  factorial_report.cc
  figures.cc
  in_process_trial.cc
  paper_data.cc
  progress.cc
  report.cc
  results.cc
  runner.cc
  sensitivity.cc
  settings.cc
  spec.cc
  spec_words.cc
  statistics.cc
  subprocess.cc
  tick_meter.cc
  trap_stats.cc
  traps.cc)
target_include_directories(umwelt_experiments PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(umwelt_experiments
  PUBLIC umwelt_client umwelt_harness umwelt_service umwelt_wire umwelt_world
         umwelt_proto CLI11::CLI11 absl::status absl::statusor absl::strings
         absl::str_format absl::synchronization absl::time
         absl::flat_hash_set spdlog::spdlog Threads::Threads
  PRIVATE umwelt_warnings)
umwelt_use_pch(umwelt_experiments)

# Enaction traces (trace.h): rows from recordings and tick streams, their
# CSV and their gnuplot picture.
target_sources(umwelt_experiments PRIVATE gnuplot.cc trace.cc trace_plot.cc
  trap_traces.cc)
target_link_libraries(umwelt_experiments PUBLIC umwelt_record)
