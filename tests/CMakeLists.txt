# Tests mirror the source tree. Labels: unit, mpi, insitu, validation.
find_package(GTest REQUIRED)

set(GRAINFLOW_MPIEXEC ${MPIEXEC_EXECUTABLE} --oversubscribe)
# Open MPI refuses to run as root (CI does) without these.
set(GRAINFLOW_TEST_ENV "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")

# grainflow_unit_test(NAME SOURCES... [LABEL label]): one GoogleTest executable run serially.
function(grainflow_unit_test name)
  cmake_parse_arguments(ARG "" "LABEL" "SOURCES" ${ARGN})
  if(NOT ARG_LABEL)
    set(ARG_LABEL unit)
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE grainflow_engine grainflow_test_main)
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES LABELS ${ARG_LABEL} ENVIRONMENT "${GRAINFLOW_TEST_ENV}")
endfunction()

# grainflow_mpi_test(NAME SOURCES... RANKS n...): one GoogleTest executable, run under mpirun
# once per rank count (label mpi); each run is a test NAME_npN.
function(grainflow_mpi_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;RANKS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE grainflow_engine grainflow_test_main)
  foreach(n IN LISTS ARG_RANKS)
    add_test(NAME ${name}_np${n}
             COMMAND ${GRAINFLOW_MPIEXEC} -n ${n} $<TARGET_FILE:${name}>)
    set_tests_properties(${name}_np${n} PROPERTIES LABELS mpi ENVIRONMENT "${GRAINFLOW_TEST_ENV}"
                                                   PROCESSORS ${n} TIMEOUT 600)
  endforeach()
endfunction()

# GoogleTest main with MPI initialised (engine code reduces over a communicator).
add_library(grainflow_test_main STATIC support/mpi_gtest_main.cpp)
target_link_libraries(grainflow_test_main PUBLIC grainflow_engine GTest::gtest)
target_include_directories(grainflow_test_main PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

add_subdirectory(engine)
add_subdirectory(cli)
add_subdirectory(validation)
add_subdirectory(figures)
if(GRAINFLOW_INSITU)
  add_subdirectory(insitu)
endif()
