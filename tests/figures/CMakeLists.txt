# The figure script (docs/figures/make_figures.py) on two real runs' CSVs. Debian's Python, which
# has Debian's matplotlib: a pyenv or virtualenv python3 earlier on PATH may not.
find_program(GRAINFLOW_SYSTEM_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT GRAINFLOW_SYSTEM_PYTHON)
  find_package(Python3 REQUIRED COMPONENTS Interpreter)
  set(GRAINFLOW_SYSTEM_PYTHON ${Python3_EXECUTABLE})
endif()
add_test(NAME figures_from_run_csvs
         COMMAND ${GRAINFLOW_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_make_figures.py
                 ${PROJECT_SOURCE_DIR}/docs/figures/make_figures.py
                 ${PROJECT_SOURCE_DIR}/tests/data/figure_runs)
set_tests_properties(figures_from_run_csvs PROPERTIES LABELS unit)

# The scaling model (docs/figures/speedup.py) on a small discharge it runs itself: 2 ranks with
# checkpoints, then a 3-rank window restarted from one of them.
if(TARGET grainflow)
  add_test(NAME scaling_model_on_a_small_discharge
           COMMAND ${GRAINFLOW_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_scaling_model.py
                   $<TARGET_FILE:grainflow> "${MPIEXEC_EXECUTABLE} --oversubscribe"
                   ${PROJECT_SOURCE_DIR}/tests/data/run_cases/tiny_fill.toml
                   ${PROJECT_SOURCE_DIR}/docs/figures/speedup.py
                   ${PROJECT_SOURCE_DIR}/tests/benchmarks/window_case.py
                   ${PROJECT_SOURCE_DIR}/tests/data/figure_runs
                   ${CMAKE_CURRENT_BINARY_DIR}/scaling_model_out)
  set_tests_properties(scaling_model_on_a_small_discharge PROPERTIES
    LABELS mpi PROCESSORS 3 TIMEOUT 600 ENVIRONMENT "${GRAINFLOW_TEST_ENV}")
endif()
