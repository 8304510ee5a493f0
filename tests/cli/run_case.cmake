# End-to-end tests of `grainflow run` and of the command line. A CMake -P script:
#   -DMODE=summary  -DCASE=f.toml -DOUT=dir [-DMAX_KE=J] ["-DEXPECT=text;text"]  exit 0;
#                   summary.json has every field, particles_final = particles_initial, and (if
#                   given) kinetic energy <= MAX_KE and stdout holds every text of EXPECT and,
#                   for a case without [discharge], no discharge fields
#   -DMODE=discharge -DCASE=f.toml -DOUT=dir -DMIN_MASS=kg -DMAX_MASS=kg  a case whose particles
#                   all pass the discharge plane: discharge.csv with its header, its last row
#                   all below; summary.json's discharged mass in [MIN_MASS, MAX_MASS], a steady
#                   rate > 0, Beverloo's rate, and the closing discharge line
#   -DMODE=failure  -DCASE=f.toml -DOUT=dir               exit 1, the message names step and particle
#   -DMODE=usage                                          --help/--version exit 0, misuse exits 2
#   -DMODE=mpi_bad  -DCASE=bad.toml -DMPIEXEC=cmd;args    check under mpirun: exit 2, one message
#   -DMODE=mpi_run  -DCASE=f.toml -DOUT=dir -DMPIEXEC=... -DRANKS=n   run on n ranks: exit 0,
#                   particles conserved, rank_grid and rebalances in summary.json, a per-rank
#                   diagnostics.csv
#   -DMODE=mpi_failure -DCASE=f.toml -DOUT=dir -DMPIEXEC=...  a run failing on one rank stops
#                   every rank with exit 1 and one message naming step and particle
#   -DMODE=decomposition -DCASE=f.toml -DOUT=dir -DMPIEXEC=...  check --ranks, and a grid that
#                   does not match the ranks of mpirun, are refused with exit 2 and one message
#   -DMODE=fill_restart -DCASE=f.toml -DOUT=dir -DMPIEXEC=...  a [filling] case on 2 ranks
#                   writes filled.h5 and the filling fields; a restart from it on 3 ranks
#                   continues to the same end with every particle; damaged, missing and
#                   mismatched checkpoints are refused with exit 2 and one message
#   -DMODE=fill_discharge -DCASE=f.toml -DOUT=dir -DMPIEXEC=... -DRANKS=n -DMIN_MASS=kg  a
#                   [filling] case fills (filled.h5), discharges at least MIN_MASS, keeps
#                   every particle
cmake_minimum_required(VERSION 3.25)

include(${CMAKE_CURRENT_LIST_DIR}/cli_common.cmake)

# Under mpirun an error must be printed by one rank only.
function(require_once text regex what)
  string(REGEX MATCHALL "${regex}" found "${text}")
  list(LENGTH found n)
  if(NOT n EQUAL 1)
    message(FATAL_ERROR "expected ${what} once, printed ${n} times:\n${text}")
  endif()
endfunction()

function(require_code prefix expected what)
  if(NOT "${${prefix}_code}" STREQUAL "${expected}")
    message(FATAL_ERROR "${what}: exit code ${${prefix}_code}, expected ${expected}\n"
                        "stdout:\n${${prefix}_out}\nstderr:\n${${prefix}_err}")
  endif()
endfunction()

if(MODE STREQUAL "summary")
  file(REMOVE_RECURSE "${OUT}")
  run_grainflow(r run "${CASE}" --output "${OUT}")
  require_code(r 0 "grainflow run ${CASE}")
  require_contains("${r_out}" "particle-steps/s" "the progress output")
  foreach(text IN LISTS EXPECT)
    require_contains("${r_out}" "${text}" "stdout")
  endforeach()
  file(READ "${OUT}/summary.json" json)
  foreach(key ranks particles_initial particles_final steps simulated_time_s wall_time_s
              particle_steps_per_second kinetic_energy_final_J)
    string(JSON value ERROR_VARIABLE missing GET "${json}" ${key})
    if(missing)
      message(FATAL_ERROR "summary.json lacks ${key}:\n${json}")
    endif()
    set(${key} "${value}")
  endforeach()
  if(NOT particles_final EQUAL particles_initial OR particles_initial LESS 1)
    message(FATAL_ERROR "particles not conserved: ${particles_initial} -> ${particles_final}")
  endif()
  if(NOT steps GREATER 0 OR NOT ranks EQUAL 1)
    message(FATAL_ERROR "unexpected steps ${steps} or ranks ${ranks}")
  endif()
  file(READ "${CASE}" case_text)
  if(NOT case_text MATCHES "\n\\[discharge\\]")
    string(JSON ignored ERROR_VARIABLE absent GET "${json}" discharged_mass_kg)
    if(NOT absent)
      message(FATAL_ERROR "summary.json has discharge fields without [discharge]:\n${json}")
    endif()
  endif()
  if(DEFINED MAX_KE AND kinetic_energy_final_J GREATER MAX_KE)
    message(FATAL_ERROR "not at rest: kinetic energy ${kinetic_energy_final_J} J > ${MAX_KE} J")
  endif()
  message(STATUS "${particles_final} particles, ${steps} steps, KE ${kinetic_energy_final_J} J, "
                 "${particle_steps_per_second} particle-steps/s")
elseif(MODE STREQUAL "discharge")
  file(REMOVE_RECURSE "${OUT}")
  run_grainflow(r run "${CASE}" --output "${OUT}")
  require_code(r 0 "grainflow run ${CASE}")
  require_contains("${r_out}" "kg/s; Beverloo (C 0.58, k 1.5, square orifice of side s = "
                   "the closing discharge line")
  file(READ "${OUT}/summary.json" json)
  foreach(key particles_initial discharged_mass_kg discharge_rate_kg_per_s beverloo_rate_kg_per_s)
    string(JSON value ERROR_VARIABLE missing GET "${json}" ${key})
    if(missing)
      message(FATAL_ERROR "summary.json lacks ${key}:\n${json}")
    endif()
    set(${key} "${value}")
  endforeach()
  if(discharged_mass_kg LESS MIN_MASS OR discharged_mass_kg GREATER MAX_MASS)
    message(FATAL_ERROR "discharged mass ${discharged_mass_kg} kg outside [${MIN_MASS}, "
                        "${MAX_MASS}] kg, the mass of all particles")
  endif()
  if(NOT discharge_rate_kg_per_s GREATER 0 OR NOT beverloo_rate_kg_per_s GREATER 0)
    message(FATAL_ERROR "rates: steady ${discharge_rate_kg_per_s} kg/s, Beverloo "
                        "${beverloo_rate_kg_per_s} kg/s, expected both > 0")
  endif()
  file(STRINGS "${OUT}/discharge.csv" rows)
  list(LENGTH rows n_rows)
  list(GET rows 0 header)
  set(columns "time_s,step,particles_above,particles_below,mass_below_kg,total_particles,"
              "upward_crossings,particles_crossed")
  string(CONCAT columns ${columns})
  if(NOT header STREQUAL columns OR n_rows LESS 3)
    message(FATAL_ERROR "discharge.csv: header '${header}', ${n_rows} lines")
  endif()
  list(GET rows -1 last)
  string(REPLACE "," ";" last "${last}")
  list(GET last 2 above)
  list(GET last 3 below)
  list(GET last 5 total)
  if(NOT above EQUAL 0 OR NOT below EQUAL particles_initial OR NOT total EQUAL particles_initial)
    message(FATAL_ERROR "last discharge.csv row: ${above} above, ${below} below, ${total} in "
                        "all; expected all ${particles_initial} below")
  endif()
  message(STATUS "${discharged_mass_kg} kg passed, steady ${discharge_rate_kg_per_s} kg/s, "
                 "Beverloo ${beverloo_rate_kg_per_s} kg/s, ${n_rows} discharge.csv lines")
elseif(MODE STREQUAL "failure")
  run_grainflow(r run "${CASE}" --output "${OUT}")
  require_code(r 1 "grainflow run ${CASE}")
  require_contains("${r_err}" "grainflow: run failed: step " "stderr")
  require_contains("${r_err}" ": particle " "stderr")
  require_contains("${r_err}" "left the domain" "stderr")
elseif(MODE STREQUAL "usage")
  run_grainflow(v --version)
  require_code(v 0 "grainflow --version")
  require_contains("${v_out}" "grainflow " "--version")
  run_grainflow(h --help)
  require_code(h 0 "grainflow --help")
  require_contains("${h_out}" "check" "--help")
  run_grainflow(n)
  require_code(n 2 "grainflow without a subcommand")
  run_grainflow(f run --no-such-flag x.toml)
  require_code(f 2 "grainflow run --no-such-flag")
  run_grainflow(m run)
  require_code(m 2 "grainflow run without a case")
  run_grainflow(o run "${CASE}" --output /proc/no/such/dir)
  require_code(o 2 "grainflow run --output into an impossible directory")
  require_contains("${o_err}" "--output" "stderr")
elseif(MODE STREQUAL "mpi_bad")
  execute_process(COMMAND ${MPIEXEC} "${GRAINFLOW}" check "${CASE}"
    RESULT_VARIABLE code OUTPUT_VARIABLE out ERROR_VARIABLE err TIMEOUT 100)
  if(NOT code EQUAL 2)
    message(FATAL_ERROR "mpirun grainflow check ${CASE}: exit code ${code}, expected 2\n${err}")
  endif()
  require_once("${err}" "grainflow: error:" "the error")
elseif(MODE STREQUAL "mpi_run")
  file(REMOVE_RECURSE "${OUT}")
  execute_process(COMMAND ${MPIEXEC} -np ${RANKS} "${GRAINFLOW}" run "${CASE}" --output "${OUT}"
    RESULT_VARIABLE r_code OUTPUT_VARIABLE r_out ERROR_VARIABLE r_err TIMEOUT 300)
  require_code(r 0 "mpirun -np ${RANKS} grainflow run ${CASE}")
  require_contains("${r_out}" "imbalance" "the progress output")
  file(READ "${OUT}/summary.json" json)
  foreach(key ranks particles_initial particles_final imbalance_final rebalances)
    string(JSON ${key} GET "${json}" ${key})
  endforeach()
  string(JSON grid_z GET "${json}" rank_grid 2)
  if(NOT ranks EQUAL RANKS OR NOT grid_z EQUAL RANKS)
    message(FATAL_ERROR "expected ${RANKS} ranks in slabs along z:\n${json}")
  endif()
  if(NOT particles_final EQUAL particles_initial OR particles_initial LESS 1)
    message(FATAL_ERROR "particles not conserved: ${particles_initial} -> ${particles_final}")
  endif()
  if(imbalance_final LESS 1)
    message(FATAL_ERROR "imbalance_final ${imbalance_final} < 1: it is max / mean")
  endif()
  file(STRINGS "${OUT}/diagnostics.csv" rows)
  list(LENGTH rows n_rows)
  list(GET rows 0 header)
  math(EXPR last "${RANKS} - 1")
  require_contains("${header}" "imbalance,rebalances,plane_z_1" "the diagnostics header")
  require_contains("${header}" "list_builds_per_step,particles_0," "the diagnostics header")
  require_contains("${header}"
                   "particles_${last},contacts_${last},compute_s_${last},comm_s_${last},ghosts_${last},messages_${last},message_bytes_${last}"
                   "the diagnostics header")
  if(n_rows LESS 3)
    message(FATAL_ERROR "diagnostics.csv has ${n_rows} lines")
  endif()
  message(STATUS "${RANKS} ranks: ${particles_final} particles, imbalance ${imbalance_final}, "
                 "${rebalances} rebalances, ${n_rows} diagnostics lines")
elseif(MODE STREQUAL "mpi_failure")
  execute_process(COMMAND ${MPIEXEC} "${GRAINFLOW}" run "${CASE}" --output "${OUT}"
    RESULT_VARIABLE r_code OUTPUT_VARIABLE r_out ERROR_VARIABLE r_err TIMEOUT 300)
  require_code(r 1 "mpirun grainflow run ${CASE}")
  require_once("${r_err}" "grainflow: run failed:" "the failure")
  require_contains("${r_err}" "left the domain" "stderr")
  if(r_err MATCHES "another rank failed")
    message(FATAL_ERROR "a rank that did not fail printed:\n${r_err}")
  endif()
elseif(MODE STREQUAL "decomposition")
  run_grainflow(ok check "${CASE}" --ranks 4)
  require_code(ok 0 "grainflow check --ranks 4")
  require_contains("${ok_out}" "ok for 4 ranks" "stdout")
  run_grainflow(many check "${CASE}" --ranks 200)
  require_code(many 2 "grainflow check --ranks 200")
  require_contains("${many_err}" "decomposition.axis" "stderr")
  # A grid of 4 ranks, run on 3.
  file(READ "${CASE}" text)
  file(MAKE_DIRECTORY "${OUT}")
  file(WRITE "${OUT}/grid.toml" "${text}\n[decomposition]\ngrid = [2, 1, 2]\n")
  run_grainflow(grid check "${OUT}/grid.toml")
  require_code(grid 0 "grainflow check of a 2 x 1 x 2 grid")
  execute_process(COMMAND ${MPIEXEC} -np 3 "${GRAINFLOW}" run "${OUT}/grid.toml" --output "${OUT}"
    RESULT_VARIABLE code OUTPUT_VARIABLE out ERROR_VARIABLE err TIMEOUT 100)
  if(NOT code EQUAL 2)
    message(FATAL_ERROR "a 4-rank grid run on 3 ranks: exit code ${code}, expected 2\n${err}")
  endif()
  require_once("${err}" "grainflow: error:" "the error")
  require_contains("${err}" "decomposition.grid" "stderr")
elseif(MODE STREQUAL "fill_restart")
  file(REMOVE_RECURSE "${OUT}")
  execute_process(COMMAND ${MPIEXEC} -np 2 "${GRAINFLOW}" run "${CASE}" --output "${OUT}/fill"
    RESULT_VARIABLE f_code OUTPUT_VARIABLE f_out ERROR_VARIABLE f_err TIMEOUT 300)
  require_code(f 0 "mpirun -np 2 grainflow run ${CASE}")
  require_contains("${f_out}" "filled: settled at t = " "the filling log")
  if(NOT EXISTS "${OUT}/fill/filled.h5")
    message(FATAL_ERROR "no filled.h5 after filling:\n${f_out}")
  endif()
  file(READ "${OUT}/fill/summary.json" fill_json)
  foreach(key particles_initial particles_final steps settled_time_s gate_open_time_s
              filling_wall_time_s discharge_wall_time_s discharged_mass_kg)
    string(JSON fill_${key} GET "${fill_json}" ${key})
  endforeach()
  if(NOT fill_particles_final EQUAL fill_particles_initial OR NOT fill_settled_time_s GREATER 0
     OR NOT fill_discharged_mass_kg GREATER 0)
    message(FATAL_ERROR "filling run: unexpected summary:\n${fill_json}")
  endif()

  # The filled bed continues on 3 ranks to the same end, with every particle.
  execute_process(COMMAND ${MPIEXEC} -np 3 "${GRAINFLOW}" run "${CASE}" --output "${OUT}/restart"
                          --restart "${OUT}/fill/filled.h5"
    RESULT_VARIABLE r_code OUTPUT_VARIABLE r_out ERROR_VARIABLE r_err TIMEOUT 300)
  require_code(r 0 "mpirun -np 3 grainflow run --restart filled.h5")
  require_contains("${r_out}" "restarting from" "the restart's first line")
  if(r_out MATCHES "filled: settled")
    message(FATAL_ERROR "the restart filled again:\n${r_out}")
  endif()
  file(READ "${OUT}/restart/summary.json" json)
  foreach(key ranks particles_initial particles_final steps settled_time_s start_step)
    string(JSON ${key} GET "${json}" ${key})
  endforeach()
  if(NOT ranks EQUAL 3 OR NOT particles_initial EQUAL fill_particles_initial
     OR NOT particles_final EQUAL fill_particles_initial OR NOT steps EQUAL fill_steps
     OR NOT settled_time_s EQUAL fill_settled_time_s OR NOT start_step GREATER 0)
    message(FATAL_ERROR "restart: unexpected summary:\n${json}\nfilling run:\n${fill_json}")
  endif()

  # Refused, never half-read: exit 2 and one message naming the file.
  function(require_refused file expect what)
    execute_process(COMMAND ${MPIEXEC} -np 2 "${GRAINFLOW}" run ${ARGN} --output "${OUT}/bad"
                            --restart "${file}"
      RESULT_VARIABLE code OUTPUT_VARIABLE out ERROR_VARIABLE err TIMEOUT 120)
    if(NOT code EQUAL 2)
      message(FATAL_ERROR "${what}: exit code ${code}, expected 2\n${out}\n${err}")
    endif()
    require_once("${err}" "grainflow: error:" "the error (${what})")
    require_contains("${err}" "${file}" "the error (${what})")
    require_contains("${err}" "${expect}" "the error (${what})")
  endfunction()
  file(SIZE "${OUT}/fill/filled.h5" size)
  math(EXPR half "${size} / 2")
  file(COPY_FILE "${OUT}/fill/filled.h5" "${OUT}/truncated.h5")
  execute_process(COMMAND truncate -s ${half} "${OUT}/truncated.h5" RESULT_VARIABLE t_code)
  if(NOT t_code EQUAL 0)
    message(FATAL_ERROR "truncate failed")
  endif()
  require_refused("${OUT}/truncated.h5" "truncated or damaged" "a truncated checkpoint" "${CASE}")
  require_refused("${OUT}/missing.h5" "no such file" "a missing checkpoint" "${CASE}")
  file(WRITE "${OUT}/text.h5" "not a checkpoint\n")
  require_refused("${OUT}/text.h5" "not a grainflow checkpoint" "a text file" "${CASE}")
  file(READ "${CASE}" text)
  string(REPLACE "friction = 0.4" "friction = 0.5" other "${text}")
  file(WRITE "${OUT}/other_friction.toml" "${other}")
  require_refused("${OUT}/fill/filled.h5" "materials.particle.friction" "another case's checkpoint"
                  "${OUT}/other_friction.toml")
elseif(MODE STREQUAL "fill_discharge")
  file(REMOVE_RECURSE "${OUT}")
  execute_process(COMMAND ${MPIEXEC} -np ${RANKS} "${GRAINFLOW}" run "${CASE}" --output "${OUT}"
    RESULT_VARIABLE r_code OUTPUT_VARIABLE r_out ERROR_VARIABLE r_err TIMEOUT 1800)
  require_code(r 0 "mpirun -np ${RANKS} grainflow run ${CASE}")
  require_contains("${r_out}" "filled: settled at t = " "the filling log")
  require_contains("${r_out}" "discharge: " "the closing lines")
  if(NOT EXISTS "${OUT}/filled.h5")
    message(FATAL_ERROR "no filled.h5:\n${r_out}")
  endif()
  file(READ "${OUT}/summary.json" json)
  foreach(key particles_initial particles_final discharged_mass_kg settled_time_s)
    string(JSON ${key} GET "${json}" ${key})
  endforeach()
  if(NOT particles_final EQUAL particles_initial OR discharged_mass_kg LESS MIN_MASS)
    message(FATAL_ERROR "expected every particle kept and >= ${MIN_MASS} kg discharged:\n${json}")
  endif()
  # Every sample accounts for every particle once: above the orifice plane or below it.
  file(STRINGS "${OUT}/discharge.csv" rows)
  list(POP_FRONT rows header)
  require_contains("${header}" "particles_above,particles_below" "the discharge.csv header")
  list(LENGTH rows n_rows)
  foreach(row IN LISTS rows)
    string(REPLACE "," ";" f "${row}")
    list(GET f 2 above)
    list(GET f 3 below)
    math(EXPR sum "${above} + ${below}")
    if(NOT sum EQUAL particles_initial)
      message(FATAL_ERROR "discharge.csv row ${row}: ${above} + ${below} != ${particles_initial}")
    endif()
  endforeach()
  if(NOT below EQUAL 0 AND n_rows GREATER 10)
    message(STATUS "settled at ${settled_time_s} s, ${discharged_mass_kg} kg discharged, "
                   "${n_rows} samples each accounting for all ${particles_initial} particles")
  else()
    message(FATAL_ERROR "expected particles below the orifice at the end and > 10 samples")
  endif()
else()
  message(FATAL_ERROR "run_case.cmake: unknown MODE '${MODE}'")
endif()
