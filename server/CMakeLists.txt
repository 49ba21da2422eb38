add_subdirectory(record)
add_subdirectory(service)

add_executable(umwelt-server main.cc)
target_link_libraries(umwelt-server PRIVATE umwelt_service CLI11::CLI11 umwelt_warnings)
umwelt_use_pch(umwelt-server)
