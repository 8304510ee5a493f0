# libFuzzer targets over the input readers (GRAINFLOW_FUZZ=ON, clang only). Not tests: they
# run for a fixed time through tests/fuzz/run_fuzzers.sh, never in CI or ctest.
foreach(target case_reader_fuzz checkpoint_reader_fuzz)
  add_executable(${target} ${target}.cpp fuzz_input_file.cpp)
  target_link_libraries(${target} PRIVATE grainflow_engine)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()
