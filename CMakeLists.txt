cmake_minimum_required(VERSION 3.25)
project(grainflow VERSION 0.1.0 LANGUAGES C CXX)

# The in-situ layer needs ParaView 5.11 (Catalyst); an engine-only build simulates without it.
option(GRAINFLOW_INSITU "Build the ParaView Catalyst in-situ layer" ON)
option(GRAINFLOW_TESTS "Build the tests" ON)
# libFuzzer targets over the case and checkpoint readers (tests/fuzz), with every file built
# under AddressSanitizer and UBSan. Needs clang: configure a separate build directory with
# -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang -DGRAINFLOW_INSITU=OFF.
option(GRAINFLOW_FUZZ "Build the libFuzzer targets (clang only)" OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Open MPI with both languages: ParaView's CMake config asks for MPI::MPI_C.
find_package(MPI REQUIRED COMPONENTS C CXX)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)

add_compile_options(-Wall -Wextra -Wpedantic)
# Nothing reads errno after a math call: without it std::sqrt is one instruction, packed in the
# contact law's lanes (engine/lanes), instead of a call on a negative argument.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  add_compile_options(-fno-math-errno)
endif()
# Built without AVX (GRAINFLOW_ARCH=none) or without AVX-512, GCC notes that the lanes' 32- or
# 64-byte vectors are passed unlike in a build with them; they are never passed between code
# built both ways.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  add_compile_options(-Wno-psabi)
endif()
include(cmake/GrainflowArch.cmake)
if(GRAINFLOW_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "GRAINFLOW_FUZZ needs clang (libFuzzer), not ${CMAKE_CXX_COMPILER_ID}: "
      "configure with -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()

add_subdirectory(engine)
add_subdirectory(insitu)

if(GRAINFLOW_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(GRAINFLOW_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
