# Runs `grainflow run` on a small case with an [insitu] table and checks what the in-situ layer
# wrote. Invoked by ctest with cmake -P (see CMakeLists.txt here).
#
# Variables (-D):
#   MODE        pipelines | v2 | error | identical | own_xvfb | no_xvfb (below)
#   GRAINFLOW   the grainflow program;  PNG_CHECK  png_check;  PVPYTHON  ParaView's pvpython
#   BASE_CASE   a case whose last table is [insitu]; the test replaces that table with INSITU
#   INSITU      the [insitu] table's keys, lines separated by '|' (pipelines = [...]|interval = ...)
#   STEPS_PER_CALL  steps between Catalyst calls that INSITU asks for (interval / time.step)
#   OUT         output directory (emptied first);  NP  ranks;  MPIEXEC  "mpiexec --oversubscribe"
#   BACKEND     X, OSMesa or EGL;  XVFB_RUN  xvfb-run (may be empty)
#   LAYERS      the case's layer count;  PARTICLES  its particle count
#   TIME_STEP   the case's time.step, s;  OPENING_TIMES  for MODE opening_times (below)
#   DIAMETER    "DMIN DMAX";  DOMAIN  "XMIN YMIN ZMIN XMAX YMAX ZMAX" (the case's, for extracts)
#   SCRIPT      for MODE error: the broken script the message must name
#   LINE        for MODE error, optional: the script's line the message must name
#
# Modes:
#   pipelines  built-in pipelines: each image series holds one PNG per call, named by the steps
#              the cadence gives (0, k, 2k, ..., and the last step), none blank; the first and
#              last layers images show every layer's colour on particles in the hopper, the last
#              decomposition image every rank's; with extracts, check_extracts.py reopens the
#              .pvd files with ParaView's readers; with ffmpeg, MP4s, and with layers and
#              decomposition both, images/layers_decomposition.mp4 side by side
#   v2         a version-2 script (as Save Catalyst State writes it) wrote its PNGs at the cadence
#   error      a broken script stops the run with exit code 2 and a message naming it, in time;
#              with LINE, the message names "SCRIPT's file name, line LINE", once, and no rank
#              prints more than one Python traceback
#   identical  the same case with and without [insitu]: identical physics (reproducible mode)
#   own_xvfb   no DISPLAY and no xvfb-run: grainflow starts its own Xvfb, renders, and the server
#              is gone once the run has ended
#   no_xvfb    no DISPLAY and no Xvfb on PATH: refused with exit code 2 and a message saying so
#   opening_times  INSITU with times_after_opening = [OPENING_TIMES] (space-separated here): the
#              layers images are at step 0, every STEPS_PER_CALL, the first step at or after the
#              gate's opening plus each time, and the last step (check_opening_times.py)
cmake_minimum_required(VERSION 3.25)

foreach(var MODE GRAINFLOW BASE_CASE OUT NP MPIEXEC BACKEND)
  if(NOT DEFINED ${var} OR "${${var}}" STREQUAL "")
    message(FATAL_ERROR "run_insitu_case.cmake: -D${var}=... is required")
  endif()
endforeach()
separate_arguments(mpiexec UNIX_COMMAND "${MPIEXEC}")
set(run_mpiexec ${mpiexec})  # how run_case launches; no_xvfb changes it

# Layer and rank colours of the built-in pipelines (LAYER_COLORS in pipelines/*.py), as hues:
# blue, orange, green, red, purple, yellow, cyan, pink, lime, brown.
set(palette_hues 213 28 120 358 269 52 186 322 88 26)

file(REMOVE_RECURSE "${OUT}")
file(MAKE_DIRECTORY "${OUT}")

# OUT/<name>.toml: the base case with `insitu_text` as its [insitu] table (none if empty).
function(write_case name insitu_text)
  file(READ "${BASE_CASE}" text)
  string(FIND "${text}" "\n[insitu]" at)
  if(at LESS 0)
    message(FATAL_ERROR "${BASE_CASE} has no [insitu] table to replace")
  endif()
  string(SUBSTRING "${text}" 0 ${at} text)
  if(NOT insitu_text STREQUAL "")
    string(REPLACE "|" "\n" lines "${insitu_text}")
    string(APPEND text "\n[insitu]\n${lines}\n")
  endif()
  file(WRITE "${OUT}/${name}.toml" "${text}\n")
endfunction()

# Runs grainflow on OUT/<name>.toml into OUT/<name>/; sets <name>_result and <name>_output.
# `launch` is "xvfb" (the usual ctest way for an X-only ParaView), "bare" (as found) or a list of
# cmake -E env arguments to run it with (then without xvfb-run).
function(run_case name launch)
  set(launcher)
  if(launch STREQUAL "xvfb")
    if(BACKEND STREQUAL "X")
      if(NOT XVFB_RUN)
        message(FATAL_ERROR "This ParaView renders only through X and xvfb-run was not found")
      endif()
      set(launcher ${XVFB_RUN} -a -s "-screen 0 1280x1024x24 -noreset")
    endif()
  elseif(NOT launch STREQUAL "bare")
    set(launcher ${CMAKE_COMMAND} -E env ${launch})
  endif()
  string(TIMESTAMP started "%s")
  execute_process(
    COMMAND ${launcher} ${run_mpiexec} -n ${NP} "${GRAINFLOW}" run "${OUT}/${name}.toml" -o
            "${OUT}/${name}"
    RESULT_VARIABLE result
    OUTPUT_VARIABLE output
    ERROR_VARIABLE output
    TIMEOUT 240)
  string(TIMESTAMP finished "%s")
  math(EXPR seconds "${finished} - ${started}")
  message(STATUS "grainflow on ${NP} ranks (${name}) took ${seconds} s, exit ${result}")
  file(WRITE "${OUT}/${name}.log" "${output}")
  set(${name}_result "${result}" PARENT_SCOPE)
  set(${name}_output "${output}" PARENT_SCOPE)
endfunction()

function(require_success name)
  if(NOT ${name}_result STREQUAL "0")
    message(FATAL_ERROR "grainflow failed (${${name}_result}); its output:\n${${name}_output}")
  endif()
endfunction()

# The steps at which Catalyst is called: 0, k, 2k, ..., and the last step (from summary.json).
function(expected_steps name out_var)
  file(READ "${OUT}/${name}/summary.json" summary)
  string(JSON steps GET "${summary}" steps)
  set(list)
  set(s 0)
  while(s LESS_EQUAL steps)
    list(APPEND list ${s})
    math(EXPR s "${s} + ${STEPS_PER_CALL}")
  endwhile()
  math(EXPR remainder "${steps} % ${STEPS_PER_CALL}")
  if(NOT remainder EQUAL 0)
    list(APPEND list ${steps})
  endif()
  set(${out_var} "${list}" PARENT_SCOPE)
endfunction()

# Fails unless `dir` holds exactly PREFIX_<step padded to 6>.png for each step in `steps`.
function(require_series dir prefix steps)
  file(GLOB found RELATIVE "${dir}" "${dir}/*.png")
  list(SORT found)
  set(wanted)
  foreach(s IN LISTS steps)
    string(LENGTH "${s}" digits)
    math(EXPR pad "6 - ${digits}")
    string(REPEAT "0" ${pad} zeros)
    list(APPEND wanted "${prefix}_${zeros}${s}.png")
  endforeach()
  list(SORT wanted)
  if(NOT found STREQUAL wanted)
    message(FATAL_ERROR "${dir}: expected the images\n  ${wanted}\nfound\n  ${found}")
  endif()
  list(LENGTH found n)
  message(STATUS "${dir}: ${n} images at the requested cadence")
endfunction()

function(require_png image)
  execute_process(COMMAND "${PNG_CHECK}" "${image}" ${ARGN} RESULT_VARIABLE r OUTPUT_VARIABLE o)
  if(NOT r STREQUAL "0")
    message(FATAL_ERROR "${image} fails the image check:\n${o}")
  endif()
endfunction()

# png_check arguments requiring palette colours `indices` on `fraction` of the region each.
function(palette_args_of indices fraction out_var)
  set(args)
  list(LENGTH palette_hues size)
  foreach(k IN LISTS indices)
    math(EXPR index "${k} % ${size}")
    list(GET palette_hues ${index} hue)
    list(APPEND args --hue ${hue}:12:${fraction})
  endforeach()
  set(${out_var} "${args}" PARENT_SCOPE)
endfunction()

# The same for the first `n` palette colours.
function(palette_args n fraction out_var)
  math(EXPR last "${n} - 1")
  set(indices)
  foreach(k RANGE ${last})
    list(APPEND indices ${k})
  endforeach()
  palette_args_of("${indices}" ${fraction} args)
  set(${out_var} "${args}" PARENT_SCOPE)
endfunction()

# The ranks that own particles in the last row of a run's diagnostics.csv (written at the last
# step, that of the last image), and how many ranks there are in it.
# The ranks owning at least one `per_thousand`th of the particles at the run's last row (at
# least one particle), from its diagnostics.csv.
function(ranks_with_particles run per_thousand out_var)
  file(STRINGS "${OUT}/${run}/diagnostics.csv" lines)
  list(GET lines 0 header)
  list(GET lines -1 last)
  string(REPLACE "," ";" names "${header}")
  string(REPLACE "," ";" values "${last}")
  list(FIND names "particles" total_column)
  if(total_column LESS 0)
    message(FATAL_ERROR "${OUT}/${run}/diagnostics.csv: no column particles")
  endif()
  list(GET values ${total_column} total)
  set(ranks)
  math(EXPR top "${NP} - 1")
  foreach(r RANGE ${top})
    list(FIND names "particles_${r}" column)
    if(column LESS 0)
      message(FATAL_ERROR "${OUT}/${run}/diagnostics.csv: no column particles_${r}")
    endif()
    list(GET values ${column} count)
    math(EXPR scaled "1000 * ${count}")
    math(EXPR least "${per_thousand} * ${total}")
    if(count GREATER 0 AND NOT scaled LESS least)
      list(APPEND ranks ${r})
    endif()
  endforeach()
  set(${out_var} "${ranks}" PARENT_SCOPE)
endfunction()

if(MODE STREQUAL "pipelines")
  write_case(run "${INSITU}")
  run_case(run xvfb)
  require_success(run)
  expected_steps(run steps)
  list(LENGTH steps calls)
  set(not_blank --min-foreground 0.01 --min-colors 32)
  if(INSITU MATCHES "\"layers\"")
    require_series("${OUT}/run/images/layers" layers "${steps}")
    palette_args(${LAYERS} 0.0005 layer_hues)
    file(GLOB images "${OUT}/run/images/layers/*.png")
    foreach(image IN LISTS images)
      require_png("${image}" ${not_blank})
    endforeach()
    # The hopper, not the legend at the right, which shows every colour anyway.
    list(GET images 0 first)
    list(GET images -1 last)
    foreach(image IN ITEMS "${first}" "${last}")
      require_png("${image}" --region 0.2:0.06:0.75:1 --solid 2 ${layer_hues})
    endforeach()
  endif()
  if(INSITU MATCHES "\"decomposition\"")
    require_series("${OUT}/run/images/decomposition" decomposition "${steps}")
    file(GLOB images "${OUT}/run/images/decomposition/*.png")
    foreach(image IN LISTS images)
      require_png("${image}" ${not_blank})
    endforeach()
    # Every rank that owns particles at the end shows them in its colour: solid areas
    # (particles; --solid leaves out the boxes' outlines in the same colours) in the domain,
    # left of the labels. The dynamic planes follow measured times, so how many a rank owns
    # varies from run to run. A slab left with a sphere or two may have them hidden behind the
    # bed (seen: one sphere of 400, no pixel), so the image is asked only for the ranks owning
    # at least 2 % of the particles (8 of 400, about 140 solid pixels), at 0.0001 of the
    # region each; the extracts' check sees every rank's particles.
    ranks_with_particles(run 1 any_owning)
    list(LENGTH any_owning n_owning)
    if(n_owning LESS 2)
      message(FATAL_ERROR "${OUT}/run: ${n_owning} rank(s) own particles at the end; the "
                          "decomposition view would show no subdomains")
    endif()
    ranks_with_particles(run 20 owning)
    palette_args_of("${owning}" 0.0001 rank_hues)
    list(GET images -1 last)
    require_png("${last}" --region 0:0.06:0.55:1 --solid 2 ${rank_hues})
  endif()
  if(INSITU MATCHES "\"extracts\"")
    if(NOT PVPYTHON)
      message(FATAL_ERROR "pvpython not found: cannot reopen the extracts")
    endif()
    separate_arguments(diameter UNIX_COMMAND "${DIAMETER}")
    separate_arguments(domain UNIX_COMMAND "${DOMAIN}")
    execute_process(
      COMMAND "${PVPYTHON}" "${CMAKE_CURRENT_LIST_DIR}/check_extracts.py" "${OUT}/run/extracts"
              --particles ${PARTICLES} --ranks ${NP} --layers ${LAYERS} --diameter ${diameter}
              --domain ${domain} --calls ${calls} --gate-opens
      RESULT_VARIABLE r
      OUTPUT_VARIABLE o
      ERROR_VARIABLE o
      TIMEOUT 120)
    message(STATUS "${o}")
    if(NOT r STREQUAL "0")
      message(FATAL_ERROR "the extracts do not reopen as they should (${r})")
    endif()
  endif()
  if(INSITU MATCHES "\"layers\"" OR INSITU MATCHES "\"decomposition\"")
    file(GLOB movies "${OUT}/run/images/*/*.mp4")
    find_program(ffmpeg ffmpeg)
    if(ffmpeg AND NOT movies)
      message(FATAL_ERROR "ffmpeg is on PATH but no MP4 was assembled")
    endif()
    # Both built-in views: also side by side in one movie.
    set(side_by_side "${OUT}/run/images/layers_decomposition.mp4")
    if(ffmpeg AND INSITU MATCHES "\"layers\"" AND INSITU MATCHES "\"decomposition\"")
      if(NOT EXISTS "${side_by_side}")
        message(FATAL_ERROR "no side-by-side movie ${side_by_side}")
      endif()
      file(SIZE "${side_by_side}" bytes)
      if(bytes LESS 1000)
        message(FATAL_ERROR "${side_by_side} is only ${bytes} bytes")
      endif()
    endif()
  endif()

elseif(MODE STREQUAL "v2")
  write_case(run "${INSITU}")
  run_case(run xvfb)
  require_success(run)
  expected_steps(run steps)
  # The script's options.ExtractsOutputDirectory, relative: inside the run's output directory.
  require_series("${OUT}/run/v2_extracts" RenderView1 "${steps}")
  palette_args(${LAYERS} 0.0005 layer_hues)
  file(GLOB images "${OUT}/run/v2_extracts/*.png")
  list(GET images -1 last)
  require_png("${last}" --min-foreground 0.005 --min-colors 32 --solid 2 ${layer_hues})

elseif(MODE STREQUAL "error")
  write_case(run "${INSITU}")
  run_case(run xvfb)
  if(run_result MATCHES "timeout")
    message(FATAL_ERROR "a broken pipeline script made the run hang:\n${run_output}")
  endif()
  if(NOT run_result STREQUAL "2")
    message(FATAL_ERROR "expected exit code 2, got ${run_result}:\n${run_output}")
  endif()
  string(FIND "${run_output}" "grainflow: error: " at_error)
  string(FIND "${run_output}" "${SCRIPT}" at_script)
  if(at_error LESS 0 OR at_script LESS 0)
    message(FATAL_ERROR "the message does not name ${SCRIPT}:\n${run_output}")
  endif()
  string(REGEX MATCH "grainflow: error: [^\n]*" line "${run_output}")
  if(DEFINED LINE AND NOT LINE STREQUAL "")
    get_filename_component(script_name "${SCRIPT}" NAME)
    string(FIND "${line}" "${script_name}, line ${LINE})" at_line)
    if(at_line LESS 0)
      message(FATAL_ERROR "the message does not name ${script_name}, line ${LINE}:\n${run_output}")
    endif()
    string(REGEX MATCHALL "grainflow: error: " errors "${run_output}")
    string(REGEX MATCHALL "Traceback \\(most recent call last\\)" tracebacks "${run_output}")
    list(LENGTH errors n_errors)
    list(LENGTH tracebacks n_tracebacks)
    if(NOT n_errors EQUAL 1 OR n_tracebacks GREATER NP)
      message(FATAL_ERROR "${n_errors} error messages (expected 1) and ${n_tracebacks} "
                          "tracebacks (at most one a rank):\n${run_output}")
    endif()
  endif()
  message(STATUS "refused as it should be: ${line}")

elseif(MODE STREQUAL "identical")
  write_case(plain "")
  write_case(insitu "${INSITU}")
  run_case(plain xvfb)
  require_success(plain)
  run_case(insitu xvfb)
  require_success(insitu)
  file(GLOB images "${OUT}/insitu/images/*/*.png")
  if(NOT images)
    message(FATAL_ERROR "the run with [insitu] wrote no image")
  endif()
  file(READ "${OUT}/plain/summary.json" plain)
  file(READ "${OUT}/insitu/summary.json" insitu)
  # Everything physical; wall times, throughput, imbalance and rebalances depend on timing.
  foreach(key particles_final steps simulated_time_s kinetic_energy_final_J discharged_mass_kg
              discharge_rate_kg_per_s settled_time_s gate_open_time_s)
    string(JSON a GET "${plain}" ${key})
    string(JSON b GET "${insitu}" ${key})
    if(NOT a STREQUAL b)
      message(FATAL_ERROR "${key}: ${a} without in-situ output, ${b} with it")
    endif()
  endforeach()
  foreach(file discharge.csv)
    file(SHA256 "${OUT}/plain/${file}" a)
    file(SHA256 "${OUT}/insitu/${file}" b)
    if(NOT a STREQUAL b)
      message(FATAL_ERROR "${file} differs with in-situ output")
    endif()
  endforeach()
  string(JSON ke GET "${plain}" kinetic_energy_final_J)
  message(STATUS "identical physics with and without [insitu] (final kinetic energy ${ke} J)")

elseif(MODE STREQUAL "own_xvfb")
  if(NOT BACKEND STREQUAL "X")
    message(STATUS "this ParaView renders without X (${BACKEND}): nothing to start")
    return()
  endif()
  write_case(run "${INSITU}")
  run_case(run "--unset=DISPLAY")
  require_success(run)
  string(REGEX MATCH "private Xvfb at DISPLAY=:([0-9]+)" said "${run_output}")
  if(NOT said)
    message(FATAL_ERROR "grainflow did not say it started its own Xvfb:\n${run_output}")
  endif()
  set(display ${CMAKE_MATCH_1})
  file(GLOB images "${OUT}/run/images/*/*.png")
  if(NOT images)
    message(FATAL_ERROR "no image rendered through grainflow's own Xvfb")
  endif()
  # The server goes once the last rank has gone (its keeper stops it): allow it a few seconds.
  set(socket "/tmp/.X11-unix/X${display}")
  foreach(attempt RANGE 50)
    if(NOT EXISTS "${socket}")
      break()
    endif()
    execute_process(COMMAND ${CMAKE_COMMAND} -E sleep 0.1)
  endforeach()
  if(EXISTS "${socket}")
    message(FATAL_ERROR "grainflow's Xvfb :${display} is still running after the run")
  endif()
  message(STATUS "rendered through its own Xvfb :${display}, which is gone after the run")

elseif(MODE STREQUAL "opening_times")
  write_case(run "${INSITU}")
  run_case(run xvfb)
  require_success(run)
  separate_arguments(opening_times UNIX_COMMAND "${OPENING_TIMES}")
  execute_process(
    COMMAND "${PVPYTHON}" "${CMAKE_CURRENT_LIST_DIR}/check_opening_times.py" "${OUT}/run" layers
            ${TIME_STEP} ${STEPS_PER_CALL} ${opening_times}
    RESULT_VARIABLE check_result OUTPUT_VARIABLE check_output ERROR_VARIABLE check_output)
  message(STATUS "${check_output}")
  if(NOT check_result STREQUAL "0")
    message(FATAL_ERROR "the images are not at the times after opening")
  endif()
elseif(MODE STREQUAL "no_xvfb")
  if(NOT BACKEND STREQUAL "X")
    message(STATUS "this ParaView renders without X (${BACKEND}): no X server needed")
    return()
  endif()
  write_case(run "${INSITU}")
  # A PATH without Xvfb. Open MPI's mpiexec started by absolute path puts its own bin directory
  # (where Xvfb may be too) in front of the ranks' PATH, so it is started by name, from a
  # directory holding only it and ssh (which its launcher insists on finding).
  set(path_dir "${OUT}/path_without_xvfb")
  file(MAKE_DIRECTORY "${path_dir}")
  list(GET mpiexec 0 mpiexec_program)
  get_filename_component(mpiexec_name "${mpiexec_program}" NAME)
  file(CREATE_LINK "${mpiexec_program}" "${path_dir}/${mpiexec_name}" SYMBOLIC)
  find_program(ssh ssh)
  if(ssh)
    file(CREATE_LINK "${ssh}" "${path_dir}/ssh" SYMBOLIC)
  endif()
  set(run_mpiexec ${mpiexec})
  list(REMOVE_AT run_mpiexec 0)
  list(PREPEND run_mpiexec ${mpiexec_name})
  run_case(run "--unset=DISPLAY;PATH=${path_dir}")
  if(NOT run_result STREQUAL "2")
    message(FATAL_ERROR "expected exit code 2 without Xvfb, got ${run_result}:\n${run_output}")
  endif()
  string(FIND "${run_output}" "Xvfb was not found on PATH" at)
  if(at LESS 0)
    message(FATAL_ERROR "the message does not say that Xvfb is missing:\n${run_output}")
  endif()
  message(STATUS "refused without Xvfb, as it should be")

else()
  message(FATAL_ERROR "run_insitu_case.cmake: unknown MODE ${MODE}")
endif()
