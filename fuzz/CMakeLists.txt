# The recording reader's libFuzzer target (deploy/fuzz.sh builds it with
# clang-14 in build-fuzz and runs it over fuzz/corpus for a bounded time).
add_executable(recording_fuzz recording_fuzz.cc)
target_link_libraries(recording_fuzz PRIVATE umwelt_record)
target_link_options(recording_fuzz PRIVATE -fsanitize=fuzzer,address)
