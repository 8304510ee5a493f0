# In-situ tests (label: insitu). Need GRAINFLOW_INSITU=ON; see cmake/GrainflowParaView.cmake.

# catalyst_smoke: the heaviest part of the build (ParaView's legacy Catalyst API, Python
# pipelines, IceT compositing over MPI, off-screen rendering) in one small program.
add_executable(catalyst_smoke catalyst_smoke.cpp)
target_link_libraries(catalyst_smoke PRIVATE grainflow_catalyst_deps)

# png_check: is a rendered image more than background? (VTK's PNG reader; no Python needed.)
add_executable(png_check png_check.cpp)
target_link_libraries(png_check PRIVATE grainflow_catalyst_deps)

# This ParaView may render only through X: then the tests run under Xvfb (never a real display).
find_program(GRAINFLOW_XVFB_RUN xvfb-run DOC "xvfb-run, for X-only ParaView builds")
if(GRAINFLOW_RENDER_BACKEND STREQUAL "X" AND NOT GRAINFLOW_XVFB_RUN)
  message(WARNING "ParaView renders only through X and xvfb-run is missing: the insitu tests "
                  "will fail. Install xvfb and xauth (.ci/install_deps.sh).")
endif()

# Open MPI as root (CI). The embedded Python is ParaView's (/usr/lib/python3): keep a pyenv or
# virtualenv setting from redirecting it.
set(GRAINFLOW_INSITU_TEST_ENV OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1)
set(GRAINFLOW_INSITU_TEST_ENV_MODIFICATION PYTHONHOME=unset: PYTHONPATH=unset:)
list(JOIN GRAINFLOW_MPIEXEC " " grainflow_mpiexec_command)

# grainflow_catalyst_smoke_test(NAME NP n EMPTY_RANK r CHECKS "png_check args"): runs
# catalyst_smoke on n ranks (rank r hands an empty dataset; -1 for none) and checks the last PNG.
function(grainflow_catalyst_smoke_test name)
  cmake_parse_arguments(ARG "" "NP;EMPTY_RANK;CHECKS" "" ${ARGN})
  add_test(NAME ${name}
    COMMAND ${CMAKE_COMMAND}
      -DSMOKE_EXE=$<TARGET_FILE:catalyst_smoke>
      -DPNG_CHECK_EXE=$<TARGET_FILE:png_check>
      -DSCRIPT=${CMAKE_CURRENT_SOURCE_DIR}/smoke_pipeline.py
      -DOUT_DIR=${CMAKE_CURRENT_BINARY_DIR}/${name}_out
      -DMPIEXEC=${grainflow_mpiexec_command}
      -DNP=${ARG_NP}
      -DSTEPS=3
      -DPOINTS=400
      -DEMPTY_RANK=${ARG_EMPTY_RANK}
      -DBACKEND=${GRAINFLOW_RENDER_BACKEND}
      -DXVFB_RUN=${GRAINFLOW_XVFB_RUN}
      -DCHECK_ARGS=${ARG_CHECKS}
      -P ${CMAKE_CURRENT_SOURCE_DIR}/run_catalyst_smoke.cmake)
  set_tests_properties(${name} PROPERTIES
    LABELS insitu
    PROCESSORS ${ARG_NP}
    TIMEOUT 300
    ENVIRONMENT "${GRAINFLOW_INSITU_TEST_ENV}"
    ENVIRONMENT_MODIFICATION "${GRAINFLOW_INSITU_TEST_ENV_MODIFICATION}")
endfunction()

# Rank colours in smoke_pipeline.py: rank 0 blue (hue ~213 deg), 1 orange (~28), 2 green (~120).
set(hue_rank0 "--hue 213:20:0.005")
set(hue_rank1 "--hue 28:20:0.005")
set(hue_rank2 "--hue 120:20:0.005")

# Two ranks, each with a cloud of points: both must appear in the composited image.
grainflow_catalyst_smoke_test(catalyst_smoke NP 2 EMPTY_RANK -1
  CHECKS "--min-foreground 0.02 --min-colors 32 ${hue_rank0} ${hue_rank1}")

# Three ranks, the middle one empty (a drained subdomain): the others still composite.
grainflow_catalyst_smoke_test(catalyst_smoke_empty_rank NP 3 EMPTY_RANK 1
  CHECKS "--min-foreground 0.02 --min-colors 32 ${hue_rank0} ${hue_rank2}")

# --- grainflow's in-situ layer end to end (run_insitu_case.cmake) ---------------------------
# The case: tiny_hopper (400 spheres, 4 layers, about 8300 steps of 30 us) in reproducible mode;
# each test swaps its [insitu] table. A run takes 10-30 s on 2 cores.
if(TARGET grainflow)
  set(insitu_case ${PROJECT_SOURCE_DIR}/tests/data/insitu_cases/tiny_hopper.toml)

  # grainflow_insitu_test(NAME NP n MODE mode INSITU "key = value|..." [STEPS_PER_CALL k]
  #                       [SCRIPT path] [LINE n] [OPENING_TIMES "t1 t2 ..."]): one
  #                       run_insitu_case.cmake run (see its header).
  function(grainflow_insitu_test name)
    cmake_parse_arguments(ARG "" "NP;MODE;INSITU;STEPS_PER_CALL;SCRIPT;LINE;OPENING_TIMES" ""
      ${ARGN})
    add_test(NAME ${name}
      COMMAND ${CMAKE_COMMAND}
        -DMODE=${ARG_MODE}
        -DGRAINFLOW=$<TARGET_FILE:grainflow>
        -DPNG_CHECK=$<TARGET_FILE:png_check>
        -DPVPYTHON=${GRAINFLOW_PVPYTHON}
        -DBASE_CASE=${insitu_case}
        -DINSITU=${ARG_INSITU}
        -DSTEPS_PER_CALL=${ARG_STEPS_PER_CALL}
        -DSCRIPT=${ARG_SCRIPT}
        -DLINE=${ARG_LINE}
        "-DOPENING_TIMES=${ARG_OPENING_TIMES}"
        -DTIME_STEP=3.0e-5
        -DOUT=${CMAKE_CURRENT_BINARY_DIR}/${name}_out
        -DNP=${ARG_NP}
        -DMPIEXEC=${grainflow_mpiexec_command}
        -DBACKEND=${GRAINFLOW_RENDER_BACKEND}
        -DXVFB_RUN=${GRAINFLOW_XVFB_RUN}
        -DLAYERS=4
        -DPARTICLES=400
        "-DDIAMETER=1.95e-3 2.35e-3"
        "-DDOMAIN=-0.027 -0.027 -0.002 0.027 0.027 0.092"
        -P ${CMAKE_CURRENT_SOURCE_DIR}/run_insitu_case.cmake)
    set_tests_properties(${name} PROPERTIES
      LABELS insitu
      PROCESSORS ${ARG_NP}
      TIMEOUT 600
      ENVIRONMENT "${GRAINFLOW_INSITU_TEST_ENV}"
      ENVIRONMENT_MODIFICATION "${GRAINFLOW_INSITU_TEST_ENV_MODIFICATION}")
  endfunction()

  set(all_builtins "pipelines = [\"layers\", \"decomposition\", \"extracts\"]")
  # The three built-ins at a cadence in steps, on 2 ranks, and in simulated seconds on 4.
  grainflow_insitu_test(insitu_pipelines_np2 NP 2 MODE pipelines STEPS_PER_CALL 1500
    INSITU "${all_builtins}|interval_steps = 1500|image_size = [480, 360]")
  grainflow_insitu_test(insitu_pipelines_np4 NP 4 MODE pipelines STEPS_PER_CALL 1000
    INSITU "${all_builtins}|interval = 0.03|image_size = [480, 360]")
  # A version-2 script, as ParaView's File > Save Catalyst State writes it, runs unmodified.
  grainflow_insitu_test(insitu_v2_script NP 2 MODE v2 STEPS_PER_CALL 2000
    INSITU "pipelines = [\"${CMAKE_CURRENT_SOURCE_DIR}/v2_pipeline.py\"]|interval_steps = 2000")
  # A broken script stops the run (exit 2, its name in the message) on every rank, no hang:
  # a version-2 one failing as it is imported, a legacy one failing when first called.
  set(broken_import ${CMAKE_CURRENT_SOURCE_DIR}/broken_import.py)
  grainflow_insitu_test(insitu_script_error_at_import NP 3 MODE error SCRIPT ${broken_import}
    INSITU "pipelines = [\"layers\", \"${broken_import}\"]|interval_steps = 1000|image_size = [320, 240]")
  grainflow_insitu_test(insitu_script_error_at_run NP 2 MODE error
    SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/broken_runtime.py
    INSITU "pipelines = [\"${CMAKE_CURRENT_SOURCE_DIR}/broken_runtime.py\"]|interval_steps = 1000")
  # A script's sys.exit, syntax error or exception: exit 2 on every rank, the script's own line
  # in the message, one traceback at most (none for sys.exit and syntax errors) and no second
  # one from ParaView's code.
  foreach(kind_line exits:7 syntax_error:6 raises:12)
    string(REPLACE ":" ";" kind_line ${kind_line})
    list(GET kind_line 0 kind)
    list(GET kind_line 1 line)
    set(script ${CMAKE_CURRENT_SOURCE_DIR}/script_${kind}.py)
    grainflow_insitu_test(insitu_script_${kind} NP 2 MODE error SCRIPT ${script} LINE ${line}
      INSITU "pipelines = [\"${script}\"]|interval_steps = 1000")
  endforeach()
  # In-situ output leaves the physics alone.
  grainflow_insitu_test(insitu_physics_unchanged NP 2 MODE identical
    INSITU "pipelines = [\"layers\", \"extracts\"]|interval_steps = 2000|image_size = [320, 240]")
  # Images at given times after the gate opens (the paper's snapshots), besides the cadence.
  grainflow_insitu_test(insitu_times_after_opening NP 2 MODE opening_times STEPS_PER_CALL 4000
    OPENING_TIMES "0.02 0.05"
    INSITU "pipelines = [\"layers\"]|interval_steps = 4000|times_after_opening = [0.02, 0.05]|image_size = [320, 240]")
  # No DISPLAY: grainflow starts (and stops) an Xvfb of its own, or says that it cannot.
  grainflow_insitu_test(insitu_starts_own_xvfb NP 2 MODE own_xvfb
    INSITU "pipelines = [\"layers\"]|interval_steps = 3000|image_size = [320, 240]")
  grainflow_insitu_test(insitu_refuses_without_xvfb NP 2 MODE no_xvfb
    INSITU "pipelines = [\"layers\"]|interval_steps = 3000")
  # Images and extracts that cannot be written (read-only or full tmpfs where they go) stop
  # every rank with exit 1 and one message naming the file; skipped where mount is refused.
  add_test(NAME insitu_failed_writes_stop_every_rank
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/write_errors.sh $<TARGET_FILE:grainflow>
            ${MPIEXEC_EXECUTABLE} "$<$<STREQUAL:${GRAINFLOW_RENDER_BACKEND},X>:${GRAINFLOW_XVFB_RUN}>"
            ${insitu_case} ${CMAKE_CURRENT_BINARY_DIR}/write_errors)
  set_tests_properties(insitu_failed_writes_stop_every_rank PROPERTIES
    LABELS insitu
    PROCESSORS 2
    TIMEOUT 900
    SKIP_RETURN_CODE 77
    ENVIRONMENT "${GRAINFLOW_INSITU_TEST_ENV}"
    ENVIRONMENT_MODIFICATION "${GRAINFLOW_INSITU_TEST_ENV_MODIFICATION}")
endif()
