# Command-line tests of `grainflow check`: each bad case must be refused with exit code 2 and the
# message its `# expect:` line names; every shipped case must pass. The driver is a CMake script,
# so these tests need nothing beyond CMake itself.
if(NOT TARGET grainflow)
  message(STATUS "grainflow program not built: the `grainflow check` tests are skipped")
  return()
endif()

set(check_driver ${CMAKE_CURRENT_SOURCE_DIR}/check_cases.cmake)

# One test per bad case, so a failure names the case. The glob re-runs on a build when a case
# is added or removed.
file(GLOB bad_cases CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/data/bad_cases/*.toml)
foreach(case_file IN LISTS bad_cases)
  get_filename_component(stem ${case_file} NAME_WE)
  add_test(NAME cli_check_refuses_${stem}
    COMMAND ${CMAKE_COMMAND} -DGRAINFLOW=$<TARGET_FILE:grainflow> -DMODE=bad
            -DCASE=${case_file} -P ${check_driver})
  set_tests_properties(cli_check_refuses_${stem} PROPERTIES LABELS unit TIMEOUT 60)
endforeach()

# The shipped cases are globbed when the test runs, so a new case is checked without a
# re-configure.
add_test(NAME cli_check_accepts_shipped_cases
  COMMAND ${CMAKE_COMMAND} -DGRAINFLOW=$<TARGET_FILE:grainflow> -DMODE=good
          -DCASE=${PROJECT_SOURCE_DIR}/cases -P ${check_driver})
set_tests_properties(cli_check_accepts_shipped_cases PROPERTIES LABELS unit TIMEOUT 120)

# `grainflow check` prints the effective pair parameters: a wall of e = 1.0, mu = 0.2 under
# particles of e = 0.5, mu = 0.4 gives the mean, e = 0.75, mu = 0.3 (no [contacts] table);
# E* = 1e6 / (2 (1 - 0.09)) = 549451 Pa for both pairs of this one elastic material.
add_test(NAME cli_check_prints_pair_parameters
  COMMAND ${CMAKE_COMMAND} -DGRAINFLOW=$<TARGET_FILE:grainflow> -DMODE=prints
          -DCASE=${PROJECT_SOURCE_DIR}/tests/data/run_cases/wall_pair_mean.toml
          "-DEXPECT=particle-particle: E* = 549451 Pa, G* = 113122 Pa, e = 0.5, mu = 0.4, beta = -0.215454, tangential = history;mean of materials.particle and .wall): E* = 549451 Pa, G* = 113122 Pa, e = 0.75, mu = 0.3, beta = -0.0911905, tangential = history"
          -P ${check_driver})
set_tests_properties(cli_check_prints_pair_parameters PROPERTIES LABELS unit TIMEOUT 60)

# With rolling resistance, each pair's line names the model and its mu_r (rolling_plane.toml:
# contacts.rolling_friction = 0.1, the wall pair taking the same).
add_test(NAME cli_check_prints_rolling_parameters
  COMMAND ${CMAKE_COMMAND} -DGRAINFLOW=$<TARGET_FILE:grainflow> -DMODE=prints
          -DCASE=${PROJECT_SOURCE_DIR}/tests/data/validation_cases/rolling_plane.toml
          "-DEXPECT=tangential = history, rolling = epsd2, mu_r = 0.1 (k_r = k_t R*^2;mean of materials.particle and .wall): E* = 2.74725e+07 Pa"
          -P ${check_driver})
set_tests_properties(cli_check_prints_rolling_parameters PROPERTIES LABELS unit TIMEOUT 60)

# Spheres of a particle file that overlap within particles.max_initial_overlap are accepted, and
# `grainflow check` names the deepest pair: 2 mm spheres 1.99 mm apart overlap by 1 % of 1 mm.
add_test(NAME cli_check_prints_deepest_overlap
  COMMAND ${CMAKE_COMMAND} -DGRAINFLOW=$<TARGET_FILE:grainflow> -DMODE=prints
          -DCASE=${PROJECT_SOURCE_DIR}/tests/data/run_cases/particles_overlap_within_bound.toml
          "-DEXPECT=overlap_1_percent.data: deepest overlap: atoms 1 (line 12) and 2 (line 13) overlap by 1e-05 m, 1 % of the smaller radius, within particles.max_initial_overlap = 5 %"
          -P ${check_driver})
set_tests_properties(cli_check_prints_deepest_overlap PROPERTIES LABELS unit TIMEOUT 60)

# `grainflow run` end to end: summary.json, a run that fails, and the command line itself.
set(run_driver ${CMAKE_CURRENT_SOURCE_DIR}/run_case.cmake)
set(run_cases ${PROJECT_SOURCE_DIR}/tests/data/run_cases)
add_test(NAME cli_run_writes_summary
  COMMAND ${CMAKE_COMMAND} -DGRAINFLOW=$<TARGET_FILE:grainflow> -DMODE=summary
          -DCASE=${run_cases}/tiny_drop.toml -DOUT=${CMAKE_CURRENT_BINARY_DIR}/tiny_drop
          -P ${run_driver})
# `grainflow run` reports the deepest overlap of a particle file at its start, as `check` does.
add_test(NAME cli_run_prints_deepest_overlap
  COMMAND ${CMAKE_COMMAND} -DGRAINFLOW=$<TARGET_FILE:grainflow> -DMODE=summary
          -DCASE=${run_cases}/particles_overlap_within_bound.toml
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/overlap_within_bound
          "-DEXPECT=overlap_1_percent.data: deepest overlap: atoms 1 (line 12) and 2 (line 13) overlap by 1e-05 m, 1 % of the smaller radius, within particles.max_initial_overlap = 5 %"
          -P ${run_driver})
set_tests_properties(cli_run_prints_deepest_overlap PROPERTIES LABELS unit TIMEOUT 120)
add_test(NAME cli_run_stops_when_a_particle_escapes
  COMMAND ${CMAKE_COMMAND} -DGRAINFLOW=$<TARGET_FILE:grainflow> -DMODE=failure
          -DCASE=${run_cases}/escape.toml -DOUT=${CMAKE_CURRENT_BINARY_DIR}/escape
          -P ${run_driver})
# Every particle of tiny_discharge falls through the plane: 288 spheres of density 2500 kg/m^3
# with diameters in [1.95, 2.35] mm weigh between 288 * 2500 * pi/6 * d^3 = 2.7953e-3 kg
# (d = 1.95 mm) and 4.8925e-3 kg (d = 2.35 mm), rounded outwards below.
add_test(NAME cli_run_measures_discharge
  COMMAND ${CMAKE_COMMAND} -DGRAINFLOW=$<TARGET_FILE:grainflow> -DMODE=discharge
          -DCASE=${run_cases}/tiny_discharge.toml -DOUT=${CMAKE_CURRENT_BINARY_DIR}/tiny_discharge
          -DMIN_MASS=2.795e-3 -DMAX_MASS=4.893e-3 -P ${run_driver})
add_test(NAME cli_usage
  COMMAND ${CMAKE_COMMAND} -DGRAINFLOW=$<TARGET_FILE:grainflow> -DMODE=usage
          -DCASE=${run_cases}/tiny_drop.toml -P ${run_driver})
set_tests_properties(cli_run_writes_summary cli_run_measures_discharge
                     cli_run_stops_when_a_particle_escapes cli_usage
  PROPERTIES LABELS unit TIMEOUT 120)
# The README's main job: 4000 spheres settle in a box (kinetic energy near zero at the end).
add_test(NAME settle_case_comes_to_rest
  COMMAND ${CMAKE_COMMAND} -DGRAINFLOW=$<TARGET_FILE:grainflow> -DMODE=summary
          -DCASE=${PROJECT_SOURCE_DIR}/cases/settle.toml -DMAX_KE=1e-6
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/settle -P ${run_driver})
set_tests_properties(settle_case_comes_to_rest PROPERTIES LABELS validation TIMEOUT 900)

# Under mpirun every rank exits with the same code and the message is printed once.
add_test(NAME mpi_bad_case_refused_once_on_every_rank
  COMMAND ${CMAKE_COMMAND} -DGRAINFLOW=$<TARGET_FILE:grainflow> -DMODE=mpi_bad
          "-DMPIEXEC=${MPIEXEC_EXECUTABLE};--oversubscribe;-np;3"
          -DCASE=${PROJECT_SOURCE_DIR}/tests/data/bad_cases/missing_key.toml -P ${run_driver})
set_tests_properties(mpi_bad_case_refused_once_on_every_rank PROPERTIES
  LABELS mpi TIMEOUT 120 PROCESSORS 3 ENVIRONMENT "${GRAINFLOW_TEST_ENV}")

# The program on several ranks: a settling bed with dynamic planes, a failure on one rank, and
# decompositions that do not fit.
set(mpi_cases ${PROJECT_SOURCE_DIR}/tests/data/mpi_cases)
foreach(n 2 3)
  add_test(NAME mpi_run_on_${n}_ranks
    COMMAND ${CMAKE_COMMAND} -DGRAINFLOW=$<TARGET_FILE:grainflow> -DMODE=mpi_run -DRANKS=${n}
            "-DMPIEXEC=${MPIEXEC_EXECUTABLE};--oversubscribe"
            -DCASE=${mpi_cases}/settling_bed.toml -DOUT=${CMAKE_CURRENT_BINARY_DIR}/mpi_run_${n}
            -P ${run_driver})
  set_tests_properties(mpi_run_on_${n}_ranks PROPERTIES
    LABELS mpi TIMEOUT 300 PROCESSORS ${n} ENVIRONMENT "${GRAINFLOW_TEST_ENV}")
endforeach()
add_test(NAME mpi_run_failure_stops_every_rank
  COMMAND ${CMAKE_COMMAND} -DGRAINFLOW=$<TARGET_FILE:grainflow> -DMODE=mpi_failure
          "-DMPIEXEC=${MPIEXEC_EXECUTABLE};--oversubscribe;-np;3"
          -DCASE=${run_cases}/escape.toml -DOUT=${CMAKE_CURRENT_BINARY_DIR}/mpi_escape
          -P ${run_driver})
add_test(NAME mpi_decomposition_that_does_not_fit_is_refused
  COMMAND ${CMAKE_COMMAND} -DGRAINFLOW=$<TARGET_FILE:grainflow> -DMODE=decomposition
          "-DMPIEXEC=${MPIEXEC_EXECUTABLE};--oversubscribe"
          -DCASE=${mpi_cases}/settling_bed.toml -DOUT=${CMAKE_CURRENT_BINARY_DIR}/mpi_grid
          -P ${run_driver})
set_tests_properties(mpi_run_failure_stops_every_rank
                     mpi_decomposition_that_does_not_fit_is_refused PROPERTIES
  LABELS mpi TIMEOUT 300 PROCESSORS 3 ENVIRONMENT "${GRAINFLOW_TEST_ENV}")

# Filling to rest, the filled checkpoint, a restart from it on another rank count, and
# checkpoints refused.
add_test(NAME mpi_fill_and_restart_on_other_ranks
  COMMAND ${CMAKE_COMMAND} -DGRAINFLOW=$<TARGET_FILE:grainflow> -DMODE=fill_restart
          "-DMPIEXEC=${MPIEXEC_EXECUTABLE};--oversubscribe"
          -DCASE=${run_cases}/tiny_fill.toml -DOUT=${CMAKE_CURRENT_BINARY_DIR}/fill_restart
          -P ${run_driver})
set_tests_properties(mpi_fill_and_restart_on_other_ranks PROPERTIES
  LABELS mpi TIMEOUT 600 PROCESSORS 3 ENVIRONMENT "${GRAINFLOW_TEST_ENV}")

# The README's main job: the demo fills, settles and discharges on 2 ranks. Its 6000 spheres
# weigh at least 6000 * 2500 * pi/6 * (1.95 mm)^3 = 0.0583 kg; most of that must pass.
add_test(NAME demo_case_fills_and_discharges
  COMMAND ${CMAKE_COMMAND} -DGRAINFLOW=$<TARGET_FILE:grainflow> -DMODE=fill_discharge -DRANKS=2
          "-DMPIEXEC=${MPIEXEC_EXECUTABLE};--oversubscribe" -DMIN_MASS=0.05
          -DCASE=${PROJECT_SOURCE_DIR}/cases/demo.toml -DOUT=${CMAKE_CURRENT_BINARY_DIR}/demo
          -P ${run_driver})
set_tests_properties(demo_case_fills_and_discharges PROPERTIES
  LABELS validation TIMEOUT 1800 PROCESSORS 2 ENVIRONMENT "${GRAINFLOW_TEST_ENV}")

# Signals: a 2-rank run signalled mid-run (SIGTERM to one rank, SIGUSR1 to mpirun, SIGTERM to
# mpirun with a raised odls_base_sigkill_timeout) or stopped by --max-wall-time writes a
# checkpoint and summary.json, exits 143, 0 or (mpirun after SIGTERM) 1, and its restart ends
# bit-identical to the uninterrupted run (reproducible mode).
add_executable(checkpoint_digest checkpoint_digest.cpp)
target_link_libraries(checkpoint_digest PRIVATE grainflow_engine)
foreach(sig TERM USR1 MPIRUN_TERM WALL)
  add_test(NAME mpi_signal_${sig}_checkpoints_and_restarts_bit_identically
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/signal_restart.sh $<TARGET_FILE:grainflow>
            $<TARGET_FILE:checkpoint_digest> ${MPIEXEC_EXECUTABLE} ${run_cases}/signal_bed.toml
            ${CMAKE_CURRENT_BINARY_DIR}/signal_${sig} ${sig})
  set_tests_properties(mpi_signal_${sig}_checkpoints_and_restarts_bit_identically PROPERTIES
    LABELS mpi TIMEOUT 600 PROCESSORS 2 ENVIRONMENT "${GRAINFLOW_TEST_ENV}")
endforeach()

# Failed writes (a full device, a full tmpfs) stop every rank with exit 1 and one message naming
# the file; skipped (exit 77) where the test cannot mount a tmpfs.
add_test(NAME mpi_failed_writes_stop_every_rank
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/disk_errors.sh $<TARGET_FILE:grainflow>
          ${MPIEXEC_EXECUTABLE} ${run_cases}/disk_bed.toml ${CMAKE_CURRENT_BINARY_DIR}/disk_errors)
set_tests_properties(mpi_failed_writes_stop_every_rank PROPERTIES
  LABELS mpi TIMEOUT 600 PROCESSORS 2 SKIP_RETURN_CODE 77 ENVIRONMENT "${GRAINFLOW_TEST_ENV}")

# output.checkpoint_keep, stale temporaries, --restart DIR.
add_test(NAME cli_checkpoint_keep_and_restart_from_directory
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/checkpoint_keep.sh $<TARGET_FILE:grainflow>
          ${run_cases}/disk_bed.toml ${CMAKE_CURRENT_BINARY_DIR}/checkpoint_keep)
set_tests_properties(cli_checkpoint_keep_and_restart_from_directory PROPERTIES
  LABELS unit TIMEOUT 300 ENVIRONMENT "${GRAINFLOW_TEST_ENV}")
