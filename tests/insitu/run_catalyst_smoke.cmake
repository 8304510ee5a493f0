# Runs catalyst_smoke on several MPI ranks (under Xvfb when ParaView renders only through X), then
# checks that the last rendered image exists and is not blank. Invoked by ctest with cmake -P.
#
# Variables (-D): SMOKE_EXE, PNG_CHECK_EXE, SCRIPT, OUT_DIR, MPIEXEC (space-separated command,
# e.g. "mpiexec --oversubscribe"), NP, STEPS, POINTS (per rank), EMPTY_RANK (-1: none),
# BACKEND (X, OSMesa or EGL), XVFB_RUN (may be empty), CHECK_ARGS (space-separated png_check
# requirements for the last image).
cmake_minimum_required(VERSION 3.25)

foreach(var SMOKE_EXE PNG_CHECK_EXE SCRIPT OUT_DIR MPIEXEC NP STEPS POINTS EMPTY_RANK BACKEND)
  if(NOT DEFINED ${var} OR "${${var}}" STREQUAL "")
    message(FATAL_ERROR "run_catalyst_smoke.cmake: -D${var}=... is required")
  endif()
endforeach()

separate_arguments(mpiexec UNIX_COMMAND "${MPIEXEC}")
separate_arguments(check_args UNIX_COMMAND "${CHECK_ARGS}")

set(launcher)
if(BACKEND STREQUAL "X")
  if(NOT XVFB_RUN)
    message(FATAL_ERROR
      "This ParaView renders only through X (no OSMesa/EGL), and xvfb-run was not found, so "
      "there is no way to render without a display. Install xvfb and xauth "
      "(.ci/install_deps.sh), then re-run cmake.")
  endif()
  # -a picks a free display number; 24-bit visual for the OpenGL context.
  # -noreset: by default the server resets when its last client disconnects, and a rank that
  # connects during that reset is refused ("bad X server connection").
  set(launcher ${XVFB_RUN} -a -s "-screen 0 1280x1024x24 -noreset")
endif()

math(EXPR last_step "${STEPS} - 1")
string(LENGTH "${last_step}" digits)
math(EXPR pad "4 - ${digits}")
string(REPEAT "0" ${pad} zeros)
set(image "${OUT_DIR}/smoke_${zeros}${last_step}.png")

file(REMOVE_RECURSE "${OUT_DIR}")
file(MAKE_DIRECTORY "${OUT_DIR}")
string(TIMESTAMP started "%s")
execute_process(
  COMMAND ${launcher} ${mpiexec} -np ${NP} "${SMOKE_EXE}" "${SCRIPT}" "${OUT_DIR}" ${STEPS} ${POINTS}
    ${EMPTY_RANK}
  RESULT_VARIABLE run_result
  TIMEOUT 240)
string(TIMESTAMP finished "%s")
math(EXPR seconds "${finished} - ${started}")
message(STATUS "catalyst_smoke on ${NP} ranks took ${seconds} s (exit: ${run_result})")
if(NOT run_result STREQUAL "0")
  message(FATAL_ERROR "catalyst_smoke failed (${run_result})")
endif()

if(NOT EXISTS "${image}")
  file(GLOB written "${OUT_DIR}/*")
  message(FATAL_ERROR "catalyst_smoke wrote no ${image}; the output directory holds: ${written}")
endif()

execute_process(COMMAND "${PNG_CHECK_EXE}" "${image}" ${check_args} RESULT_VARIABLE check_result)
if(NOT check_result STREQUAL "0")
  message(FATAL_ERROR "${image} looks blank or lacks the rank colours (png_check: ${check_result})")
endif()
