# Benchmarks: built, never run as tests. `umwelt-bench` prints its figures
# as ratios measured in one run (see README, "Performance").
if(UMWELT_BUILD_BENCH)
  add_executable(umwelt-bench bench_main.cc)
  target_link_libraries(umwelt-bench PRIVATE umwelt_service CLI11::CLI11 umwelt_warnings)
endif()
if(UMWELT_BUILD_BENCH)
  add_executable(umwelt-agents-bench agents_bench.cc)
  target_link_libraries(umwelt-agents-bench PRIVATE umwelt_el umwelt_rl CLI11::CLI11 umwelt_warnings)
endif()
if(UMWELT_BUILD_BENCH)
  add_executable(umwelt-record-bench record_bench.cc)
  target_link_libraries(umwelt-record-bench PRIVATE umwelt_service CLI11::CLI11 umwelt_warnings)
endif()
