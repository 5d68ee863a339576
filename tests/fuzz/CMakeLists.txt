# libFuzzer harnesses (clang): the scene parser and the field-file reader. Built by
# scripts/fuzz.sh with -fsanitize=fuzzer-no-link,address,undefined on every library.
add_executable(fuzz_scene fuzz_scene.cpp)
target_link_libraries(fuzz_scene PRIVATE granflow_io)
target_link_options(fuzz_scene PRIVATE -fsanitize=fuzzer)
target_compile_options(fuzz_scene PRIVATE -fsanitize=fuzzer)

add_executable(fuzz_field_file fuzz_field_file.cpp)
target_link_libraries(fuzz_field_file PRIVATE granflow_analysis)
target_link_options(fuzz_field_file PRIVATE -fsanitize=fuzzer)
target_compile_options(fuzz_field_file PRIVATE -fsanitize=fuzzer)
