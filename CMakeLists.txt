cmake_minimum_required(VERSION 3.25)
project(grainflow VERSION 0.1.0 LANGUAGES C CXX)

# The in-situ layer needs ParaView 5.11 (Catalyst); an engine-only build simulates without it.
option(GRAINFLOW_INSITU "Build the ParaView Catalyst in-situ layer" ON)
option(GRAINFLOW_TESTS "Build the tests" ON)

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
include(cmake/GrainflowArch.cmake)

add_subdirectory(engine)
add_subdirectory(insitu)

if(GRAINFLOW_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
