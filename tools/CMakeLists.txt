# The programs: the `umwelt` tool and the two agent binaries, in build/bin.

# The agent binaries' --embedded server.
add_library(umwelt_embedded STATIC embedded/embedded_server.cc)
target_link_libraries(umwelt_embedded
  PUBLIC umwelt_harness PRIVATE umwelt_service umwelt_warnings)
umwelt_use_pch(umwelt_embedded)

# `umwelt web`: the web viewer's gateway and its page.
add_subdirectory(web)

add_executable(umwelt
  umwelt/main.cc umwelt/commands.cc umwelt/recording_commands.cc
  umwelt/sweep_commands.cc umwelt/factorial_commands.cc)
target_link_libraries(umwelt
  PRIVATE umwelt_client umwelt_experiments umwelt_record umwelt_web
          umwelt_wire CLI11::CLI11 umwelt_warnings)
umwelt_use_pch(umwelt)
# `umwelt trace` (trace_commands.h).
target_sources(umwelt PRIVATE umwelt/trace_commands.cc)

add_executable(umwelt-el umwelt-el/main.cc)
target_link_libraries(umwelt-el PRIVATE umwelt_embedded umwelt_harness umwelt_el umwelt_warnings)
umwelt_use_pch(umwelt-el)

add_executable(umwelt-rl umwelt-rl/main.cc)
target_link_libraries(umwelt-rl PRIVATE umwelt_embedded umwelt_harness umwelt_rl umwelt_warnings)
umwelt_use_pch(umwelt-rl)
