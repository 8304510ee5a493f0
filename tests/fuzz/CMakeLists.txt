# libFuzzer targets over the input readers (GRAINFLOW_FUZZ=ON, clang only). Not tests: they
# run for a fixed time through tests/fuzz/run_fuzzers.sh, never in CI or ctest.
foreach(target case_reader_fuzz checkpoint_reader_fuzz checkpoint_edit_fuzz)
  add_executable(${target} ${target}.cpp fuzz_input_file.cpp)
  target_link_libraries(${target} PRIVATE grainflow_engine)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()
# The edit fuzzer edits checkpoints through HDF5 itself, the engine's parallel build of it, and
# starts from the shipped checkpoint fixtures.
set(HDF5_PREFER_PARALLEL TRUE)
find_package(HDF5 REQUIRED COMPONENTS C)
target_include_directories(checkpoint_edit_fuzz SYSTEM PRIVATE ${HDF5_INCLUDE_DIRS})
target_link_libraries(checkpoint_edit_fuzz PRIVATE ${HDF5_LIBRARIES})
target_compile_definitions(checkpoint_edit_fuzz PRIVATE GRAINFLOW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
