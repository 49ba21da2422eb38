# One test binary per area, registered with CTest.
# The tests find the source tree through this file (tests/paths.h), not a
# path compiled in, so their objects do not depend on where the tree is.
file(WRITE ${PROJECT_BINARY_DIR}/source-dir.txt "${PROJECT_SOURCE_DIR}\n")
add_subdirectory(world)
add_subdirectory(el)
add_subdirectory(rl)
add_subdirectory(server)
add_subdirectory(record)
add_subdirectory(client)
add_subdirectory(agents)
add_subdirectory(experiments)
add_subdirectory(bench)
add_subdirectory(remote)
add_subdirectory(soak)
add_subdirectory(web)
