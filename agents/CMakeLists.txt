add_subdirectory(el)
add_subdirectory(rl)
add_subdirectory(harness)
