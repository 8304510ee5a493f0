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
