# Validation against the physics: the flat-bottomed silo of cases/validation_beverloo.toml
# discharges at Beverloo's rate. `grainflow run` on 2 ranks is the fixture (the program users
# run, output in the build tree); beverloo_discharge_test then checks its summary.json and
# discharge.csv. CTest runs the fixture first, and skips the checks when it fails.
if(NOT TARGET grainflow)
  message(STATUS "grainflow program not built: the Beverloo validation is skipped")
  return()
endif()

add_executable(beverloo_discharge_test beverloo_discharge_test.cpp)
target_link_libraries(beverloo_discharge_test PRIVATE grainflow_engine grainflow_test_main)
# Defaults for a run by hand; the tests below set both in the environment.
target_compile_definitions(beverloo_discharge_test PRIVATE
  GRAINFLOW_VALIDATION_CASE="${PROJECT_SOURCE_DIR}/cases/validation_beverloo.toml"
  GRAINFLOW_VALIDATION_OUT="${CMAKE_CURRENT_BINARY_DIR}/validation_beverloo")

# grainflow_beverloo_validation(NAME): runs cases/NAME.toml on 2 ranks as a fixture (about 4e8
# particle-steps: 2-4 minutes on 2 free cores, longer when they are shared), then the checks.
function(grainflow_beverloo_validation name)
  set(case_file ${PROJECT_SOURCE_DIR}/cases/${name}.toml)
  set(out ${CMAKE_CURRENT_BINARY_DIR}/${name})
  add_test(NAME ${name}_run
    COMMAND ${GRAINFLOW_MPIEXEC} -n 2 $<TARGET_FILE:grainflow> run ${case_file} --output ${out})
  set_tests_properties(${name}_run PROPERTIES
    LABELS validation PROCESSORS 2 TIMEOUT 1500 ENVIRONMENT "${GRAINFLOW_TEST_ENV}"
    FIXTURES_SETUP ${name})
  add_test(NAME ${name}_checks COMMAND beverloo_discharge_test)
  set_tests_properties(${name}_checks PROPERTIES
    LABELS validation TIMEOUT 60 FIXTURES_REQUIRED ${name}
    ENVIRONMENT "${GRAINFLOW_TEST_ENV};GRAINFLOW_VALIDATION_CASE=${case_file};GRAINFLOW_VALIDATION_OUT=${out}")
endfunction()

# The circular orifice Beverloo's C and k were fitted to, and a square one (its area form).
grainflow_beverloo_validation(validation_beverloo)
grainflow_beverloo_validation(validation_beverloo_square)

# Chung & Ooi (2011) Test 6 for each tangential model: `grainflow run` on one rank is the
# fixture (twelve spheres, 6000 steps, under a second), chung_ooi_test6_test compares the
# rebounds with LAMMPS' (tests/data/lammps_reference) and with rigid-body sliding.
set(test6_out ${CMAKE_CURRENT_BINARY_DIR}/chung_ooi_test6)
add_executable(chung_ooi_test6_test chung_ooi_test6_test.cpp)
target_link_libraries(chung_ooi_test6_test PRIVATE grainflow_engine grainflow_test_main)
foreach(model history mindlin_force mindlin_rescale mindlin_rescale_force)
  add_test(NAME chung_ooi_test6_${model}_run
    COMMAND $<TARGET_FILE:grainflow> run
            ${PROJECT_SOURCE_DIR}/tests/data/validation_cases/chung_ooi_test6_${model}.toml
            --output ${test6_out}/${model})
  set_tests_properties(chung_ooi_test6_${model}_run PROPERTIES
    LABELS validation TIMEOUT 120 ENVIRONMENT "${GRAINFLOW_TEST_ENV}"
    FIXTURES_SETUP chung_ooi_test6)
endforeach()
add_test(NAME chung_ooi_test6_checks COMMAND chung_ooi_test6_test)
set_tests_properties(chung_ooi_test6_checks PROPERTIES
  LABELS validation TIMEOUT 60 FIXTURES_REQUIRED chung_ooi_test6
  ENVIRONMENT "${GRAINFLOW_TEST_ENV};GRAINFLOW_TEST6_OUT=${test6_out};GRAINFLOW_TEST6_DATA=${PROJECT_SOURCE_DIR}/tests/data/lammps_reference/test6_spheres.data;GRAINFLOW_LAMMPS_TEST6=${PROJECT_SOURCE_DIR}/tests/data/lammps_reference/test6_lammps.csv")

# Chung & Ooi (2011) Tests 1, 2, 3 and 7: their case files through the engine's Simulation,
# against Hertz theory and rigid-body impulse theory computed in the test (seconds).
add_executable(chung_ooi_test chung_ooi_test.cpp)
target_link_libraries(chung_ooi_test PRIVATE grainflow_engine grainflow_test_main)
target_compile_definitions(chung_ooi_test PRIVATE
  GRAINFLOW_VALIDATION_CASES="${PROJECT_SOURCE_DIR}/tests/data/validation_cases")
add_test(NAME chung_ooi_checks COMMAND chung_ooi_test)
set_tests_properties(chung_ooi_checks PROPERTIES
  LABELS validation TIMEOUT 300 ENVIRONMENT "${GRAINFLOW_TEST_ENV}")

# Chung & Ooi (2011) Test 5 (pairs of spheres) for each tangential model against LAMMPS, as
# Test 6: `grainflow run` fixtures, then chung_ooi_test5_test.
set(test5_out ${CMAKE_CURRENT_BINARY_DIR}/chung_ooi_test5)
add_executable(chung_ooi_test5_test chung_ooi_test5_test.cpp)
target_link_libraries(chung_ooi_test5_test PRIVATE grainflow_engine grainflow_test_main)
foreach(model history mindlin_force mindlin_rescale mindlin_rescale_force)
  add_test(NAME chung_ooi_test5_${model}_run
    COMMAND $<TARGET_FILE:grainflow> run
            ${PROJECT_SOURCE_DIR}/tests/data/validation_cases/chung_ooi_test5_${model}.toml
            --output ${test5_out}/${model})
  set_tests_properties(chung_ooi_test5_${model}_run PROPERTIES
    LABELS validation TIMEOUT 120 ENVIRONMENT "${GRAINFLOW_TEST_ENV}"
    FIXTURES_SETUP chung_ooi_test5)
endforeach()
add_test(NAME chung_ooi_test5_checks COMMAND chung_ooi_test5_test)
set_tests_properties(chung_ooi_test5_checks PROPERTIES
  LABELS validation TIMEOUT 60 FIXTURES_REQUIRED chung_ooi_test5
  ENVIRONMENT "${GRAINFLOW_TEST_ENV};GRAINFLOW_TEST5_OUT=${test5_out};GRAINFLOW_TEST5_DATA=${PROJECT_SOURCE_DIR}/tests/data/lammps_reference/test5_pairs.data;GRAINFLOW_LAMMPS_TEST5=${PROJECT_SOURCE_DIR}/tests/data/lammps_reference/test5_lammps.csv")

# Rolling resistance (epsd2): a sphere rolling on a plane and resting or rolling on an incline,
# against rigid-body theory computed in the test and LIGGGHTS 3.8's run of the same sphere
# (tests/data/liggghts_reference; seconds).
add_executable(rolling_resistance_test rolling_resistance_test.cpp)
target_link_libraries(rolling_resistance_test PRIVATE grainflow_engine grainflow_test_main)
target_compile_definitions(rolling_resistance_test PRIVATE
  GRAINFLOW_VALIDATION_CASES="${PROJECT_SOURCE_DIR}/tests/data/validation_cases"
  GRAINFLOW_LIGGGHTS_REFERENCE="${PROJECT_SOURCE_DIR}/tests/data/liggghts_reference")
add_test(NAME rolling_resistance_checks COMMAND rolling_resistance_test)
set_tests_properties(rolling_resistance_checks PROPERTIES
  LABELS validation TIMEOUT 300 ENVIRONMENT "${GRAINFLOW_TEST_ENV}")
