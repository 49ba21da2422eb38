# One test binary per area, registered with CTest.
add_subdirectory(world)
add_subdirectory(el)
add_subdirectory(rl)
add_subdirectory(server)
add_subdirectory(record)
add_subdirectory(client)
add_subdirectory(agents)
add_subdirectory(bench)
