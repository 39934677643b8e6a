find_package(GTest REQUIRED)
find_package(rapidcheck REQUIRED)
include(GoogleTest)

# label_unit, label_experiment, label_fuzz build what `ctest -L <label>` runs and nothing
# else (the sanitizer build of launch/bootstrap builds only these).
add_custom_target(label_unit)
add_custom_target(label_experiment)
add_custom_target(label_fuzz)
add_dependencies(label_unit ncs)
add_dependencies(label_experiment ncs)

# One executable per area; every test case becomes a ctest entry labelled `unit`.
function(ncs_unit_test name)
  add_executable(${name} ${ARGN})
  add_dependencies(label_unit ${name})
  target_link_libraries(${name} PRIVATE ncs::warnings GTest::gtest_main rapidcheck)
  target_compile_definitions(${name} PRIVATE
    NCS_SOURCE_DIR="${PROJECT_SOURCE_DIR}" NCS_BINARY_DIR="${PROJECT_BINARY_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)
endfunction()

# An executable whose tests run in real time: each runs alone (RUN_SERIAL; why, where
# test_run is declared), and the executable is listed for ctest.real_time_tests_run_alone,
# which checks that ctest really runs every one of its tests alone.
function(ncs_real_time_tests target label timeout)
  gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${label}
    TIMEOUT ${timeout} RUN_SERIAL TRUE SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
  set_property(GLOBAL APPEND PROPERTY NCS_REAL_TIME_TESTS ${target})
endfunction()

ncs_unit_test(test_slicot unit/test_slicot.cpp)
target_link_libraries(test_slicot PRIVATE ncs::core)

ncs_unit_test(test_design unit/test_design.cpp)
target_link_libraries(test_design PRIVATE ncs::core)
ncs_unit_test(test_monitor unit/test_monitor.cpp)
target_link_libraries(test_monitor PRIVATE ncs::estimator ncs::launch Boost::headers)
ncs_unit_test(test_detection_verdict unit/test_detection_verdict.cpp)
target_link_libraries(test_detection_verdict PRIVATE ncs::estimator ncs::launch Boost::headers)
ncs_unit_test(test_registry unit/test_registry.cpp)
target_link_libraries(test_registry PRIVATE ncs::core)
ncs_unit_test(test_seeding unit/test_seeding.cpp)
target_link_libraries(test_seeding PRIVATE ncs::core)
ncs_unit_test(test_scenario unit/test_scenario.cpp)
target_link_libraries(test_scenario PRIVATE ncs::core)
ncs_unit_test(test_sim unit/test_sim.cpp)
target_link_libraries(test_sim PRIVATE ncs::launch ncs::links)
ncs_unit_test(test_sim_allocations unit/test_sim_allocations.cpp)
target_link_libraries(test_sim_allocations PRIVATE ncs::launch)
ncs_unit_test(test_sweep unit/test_sweep.cpp)
target_link_libraries(test_sweep PRIVATE ncs::launch Boost::headers fmt::fmt)
ncs_unit_test(test_stability unit/test_stability.cpp)
target_link_libraries(test_stability PRIVATE ncs::launch)
ncs_unit_test(test_coverage unit/test_coverage.cpp)
target_link_libraries(test_coverage PRIVATE ncs::launch fmt::fmt)
ncs_unit_test(test_recorder_window unit/test_recorder_window.cpp)
target_link_libraries(test_recorder_window PRIVATE ncs::launch fmt::fmt)
ncs_unit_test(test_design_codec unit/test_design_codec.cpp)
target_link_libraries(test_design_codec PRIVATE ncs::links)
ncs_unit_test(test_json_text unit/test_json_text.cpp)
target_include_directories(test_json_text PRIVATE ${PROJECT_SOURCE_DIR}/launch/src)
target_link_libraries(test_json_text PRIVATE ncs::launch)
ncs_unit_test(test_child_environment unit/test_child_environment.cpp)
target_include_directories(test_child_environment PRIVATE ${PROJECT_SOURCE_DIR}/launch/src)
target_link_libraries(test_child_environment PRIVATE ncs::launch ncs::transport ncs::dds)
ncs_unit_test(test_run_directory unit/test_run_directory.cpp)
target_include_directories(test_run_directory PRIVATE ${PROJECT_SOURCE_DIR}/launch/src)
target_link_libraries(test_run_directory PRIVATE ncs::launch ncs::lcm fmt::fmt)

# Every shipped scenario meets its own [expect] block in virtual time.
file(GLOB NCS_SCENARIOS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/scenarios/*.toml)
foreach(file ${NCS_SCENARIOS})
  get_filename_component(stem ${file} NAME_WE)
  add_test(NAME scenario.sim.${stem}
           COMMAND ncs sim ${file} --force --out ${CMAKE_CURRENT_BINARY_DIR}/runs/${stem})
  add_test(NAME scenario.design.${stem} COMMAND ncs design ${file} --json)
  set_tests_properties(scenario.sim.${stem} scenario.design.${stem} PROPERTIES LABELS unit)
endforeach()
ncs_unit_test(test_delay unit/test_delay.cpp)
target_link_libraries(test_delay PRIVATE ncs::launch ncs::plant Boost::headers fmt::fmt)
# The testbed's side of the delayed-ZOH oracle (support/delay_oracle.py).
add_executable(delayed_zoh_dump support/delayed_zoh_dump.cpp)
target_link_libraries(delayed_zoh_dump PRIVATE ncs::warnings ncs::core nlohmann_json::nlohmann_json)
add_dependencies(label_unit delayed_zoh_dump)  # oracle.delayed_zoh (unit) runs it
ncs_unit_test(test_plant unit/test_plant.cpp)
target_link_libraries(test_plant PRIVATE ncs::plant)
ncs_unit_test(test_latency_recorder unit/test_latency_recorder.cpp)
target_link_libraries(test_latency_recorder PRIVATE ncs::core)
ncs_unit_test(test_impaired_link unit/test_impaired_link.cpp)
target_link_libraries(test_impaired_link PRIVATE ncs::core Boost::headers)
ncs_unit_test(test_attacker unit/test_attacker.cpp)
target_link_libraries(test_attacker PRIVATE ncs::attacker)
ncs_unit_test(test_event_loop unit/test_event_loop.cpp)
target_link_libraries(test_event_loop PRIVATE ncs::transport)
ncs_unit_test(test_child_process unit/test_child_process.cpp)
target_link_libraries(test_child_process PRIVATE ncs::transport)
ncs_unit_test(test_netlink unit/test_netlink.cpp)
target_link_libraries(test_netlink PRIVATE ncs::transport)
ncs_unit_test(test_detectors unit/test_detectors.cpp)
target_link_libraries(test_detectors PRIVATE ncs::estimator ncs::controller ncs::launch Boost::headers)

# LCM over udpm; each test case moves itself into a private network namespace (root only).
add_executable(test_lcm_bus lcm/test_lcm_bus.cpp)
target_link_libraries(test_lcm_bus PRIVATE ncs::warnings ncs::lcm GTest::gtest_main)
gtest_discover_tests(test_lcm_bus DISCOVERY_TIMEOUT 60 PROPERTIES LABELS lcm
  SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
ncs_unit_test(test_link_factory unit/test_link_factory.cpp)
target_link_libraries(test_link_factory PRIVATE ncs::links)
ncs_unit_test(test_translators unit/test_translators.cpp)
target_link_libraries(test_translators PRIVATE ncs::lcm)
ncs_unit_test(test_csv_row_writer unit/test_csv_row_writer.cpp)
target_link_libraries(test_csv_row_writer PRIVATE ncs::launch)
ncs_unit_test(test_run_clock unit/test_run_clock.cpp)
target_link_libraries(test_run_clock PRIVATE ncs::transport)
ncs_unit_test(test_sample_clock unit/test_sample_clock.cpp)
target_link_libraries(test_sample_clock PRIVATE ncs::plant ncs::estimator ncs::controller)
ncs_unit_test(test_lcm_ports unit/test_lcm_ports.cpp)
target_link_libraries(test_lcm_ports PRIVATE ncs::lcm)
ncs_unit_test(test_lcm_decoding unit/test_lcm_decoding.cpp)
target_link_libraries(test_lcm_decoding PRIVATE ncs::lcm)
ncs_unit_test(test_control_auth unit/test_control_auth.cpp)
target_link_libraries(test_control_auth PRIVATE ncs::lcm)
add_executable(test_nodes lcm/test_nodes.cpp)
target_link_libraries(test_nodes PRIVATE ncs::warnings ncs::links GTest::gtest_main)
target_compile_definitions(test_nodes PRIVATE NCS_SOURCE_DIR="${PROJECT_SOURCE_DIR}" NCS_BINARY_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(test_nodes ncs-estimator)
gtest_discover_tests(test_nodes DISCOVERY_TIMEOUT 60 PROPERTIES LABELS lcm
  SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")

# `ncs run` end to end (real time): each test is one launcher run. Real-time tests run
# alone (RUN_SERIAL): under ctest -j, a VM or a build beside them starves the loop's
# deadlines on a 2-core machine, and a test of timing must not measure its neighbours.
# DISCOVERY_TIMEOUT goes before PROPERTIES: it is a keyword of gtest_discover_tests, and
# after PROPERTIES it ends the list, dropping every property behind it without a word
# (RUN_SERIAL was, for test_run, test_modes and test_faults). ncs_real_time_tests declares
# them all, and ctest.real_time_tests_run_alone checks what ctest ends up with.
add_executable(read_log lcm/read_log.c)
target_link_libraries(read_log PRIVATE ncs::msgs_c)
add_executable(test_run lcm/test_run.cpp)
target_include_directories(test_run PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(test_run PRIVATE ncs::warnings ncs::msgs ncs::transport GTest::gtest_main nlohmann_json::nlohmann_json)
target_compile_definitions(test_run PRIVATE NCS_SOURCE_DIR="${PROJECT_SOURCE_DIR}" NCS_BINARY_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(test_run ncs ncs-plant ncs-estimator ncs-controller ncs-attacker read_log)
ncs_real_time_tests(test_run lcm 120)
add_executable(test_modes lcm/test_modes.cpp)
target_include_directories(test_modes PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(test_modes PRIVATE ncs::warnings ncs::transport GTest::gtest_main nlohmann_json::nlohmann_json)
target_compile_definitions(test_modes PRIVATE NCS_SOURCE_DIR="${PROJECT_SOURCE_DIR}" NCS_BINARY_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(test_modes ncs ncs-plant ncs-estimator ncs-controller ncs-attacker)
ncs_real_time_tests(test_modes lcm 120)
# The fault table against `ncs run` (label hostile): a process killed or stopped, the
# launcher interrupted or killed, a full disk, and forged, replayed and flooded control
# messages (forge_control); real time, so alone (RUN_SERIAL).
add_executable(forge_control lcm/forge_control.cpp)
target_link_libraries(forge_control PRIVATE ncs::warnings ncs::msgs ncs::lcm)
add_executable(test_faults lcm/test_faults.cpp)
target_include_directories(test_faults PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(test_faults PRIVATE ncs::warnings ncs::lcm ncs::transport GTest::gtest_main nlohmann_json::nlohmann_json)
target_compile_definitions(test_faults PRIVATE NCS_SOURCE_DIR="${PROJECT_SOURCE_DIR}" NCS_BINARY_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(test_faults ncs ncs-plant ncs-estimator ncs-controller forge_control)
ncs_real_time_tests(test_faults hostile 120)
add_subdirectory(dds)
add_subdirectory(can)
add_subdirectory(experiments)
add_subdirectory(fuzz)

# summary.json of ncs sim against its one schema (tests/lcm/test_modes.cpp does ncs run's).
find_program(NCS_PYTHON3 python3)
foreach(stem cart_pole attacks/cart_pole_bias attacks/qt_pminus_dos)
  string(REPLACE "/" "_" id ${stem})
  set(dir ${CMAKE_CURRENT_BINARY_DIR}/runs/schema_${id})
  add_test(NAME schema.sim.${id}
           COMMAND sh -c "\"$0\" sim \"$1\" --force --out \"$2\" -q && \"$3\" \"$4\" \"$5\" \"$2/summary.json\""
                   $<TARGET_FILE:ncs> ${PROJECT_SOURCE_DIR}/scenarios/${stem}.toml ${dir}
                   ${NCS_PYTHON3} ${PROJECT_SOURCE_DIR}/tests/support/validate_summary.py
                   ${PROJECT_SOURCE_DIR}/docs/summary.schema.json)
  set_tests_properties(schema.sim.${id} PROPERTIES LABELS unit)
endforeach()

# Every test of the real-time executables (ncs_real_time_tests) is RUN_SERIAL as ctest sees
# it, not only as written.
get_property(real_time_tests GLOBAL PROPERTY NCS_REAL_TIME_TESTS)
add_test(NAME ctest.real_time_tests_run_alone
         COMMAND ${NCS_PYTHON3} ${PROJECT_SOURCE_DIR}/tests/support/check_run_serial.py
                 ${CMAKE_CTEST_COMMAND} ${PROJECT_BINARY_DIR} ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}
                 ${real_time_tests})
set_tests_properties(ctest.real_time_tests_run_alone PROPERTIES LABELS unit)

# libddsc (and iceoryx, libssl, libacl behind it) and libcrypto are opened on a process's
# first call (transport/dds/src/cyclone_library.cpp, transport/src/openssl_library.cpp): no
# executable may load them at start-up. The loader names each library under LD_DEBUG=files.
# Linked as `ncs` is (ncs::launch, ncs::links), test_lazy_libraries checks the first call.
ncs_unit_test(test_lazy_libraries unit/test_lazy_libraries.cpp)
target_link_libraries(test_lazy_libraries PRIVATE ncs::launch ncs::links ncs::dds)
foreach(exe ncs ncs-plant ncs-estimator ncs-controller ncs-attacker)
  set(option --help)
  if(exe STREQUAL "ncs")
    set(option --version)
  endif()
  add_test(NAME startup.lazy_libraries.${exe}
           COMMAND ${CMAKE_COMMAND} -E env LD_DEBUG=files $<TARGET_FILE:${exe}> ${option})
  set_tests_properties(startup.lazy_libraries.${exe} PROPERTIES LABELS unit
                       FAIL_REGULAR_EXPRESSION "file=libddsc|file=libcrypto")
  add_dependencies(label_unit ${exe})
endforeach()

# The Fortran routines core/src/slicot.cpp calls from two threads at once keep no static
# state, read from the machine code of the libraries ncs loads (binutils' objdump).
add_test(NAME fortran.reentrant_routines
         COMMAND ${NCS_PYTHON3} ${PROJECT_SOURCE_DIR}/tests/support/fortran_reentrancy.py
                 $<TARGET_FILE:ncs> sb02od_ ab08nd_ dggev_ dgees_)
set_tests_properties(fortran.reentrant_routines PROPERTIES LABELS unit TIMEOUT 300)

# The stability basis and intermittent-observation estimation against numpy/scipy
# (python3-scipy): the oracle computes the papers' numbers itself and only runs ncs.
set(NCS_PYTHON3_SCIPY "")
foreach(candidate ${NCS_PYTHON3} /usr/bin/python3)
  if(NOT NCS_PYTHON3_SCIPY AND EXISTS "${candidate}")
    execute_process(COMMAND "${candidate}" -c "import numpy, scipy.linalg"
                    RESULT_VARIABLE ncs_scipy_rc OUTPUT_QUIET ERROR_QUIET)
    if(ncs_scipy_rc EQUAL 0)
      set(NCS_PYTHON3_SCIPY "${candidate}")
    endif()
  endif()
endforeach()

# `ncs report` draws with Debian's matplotlib (python3-matplotlib).
set(NCS_PYTHON3_MATPLOTLIB "")
foreach(candidate /usr/bin/python3 ${NCS_PYTHON3})
  if(NOT NCS_PYTHON3_MATPLOTLIB AND EXISTS "${candidate}")
    execute_process(COMMAND "${candidate}" -c "import matplotlib, numpy"
                    RESULT_VARIABLE ncs_mpl_rc OUTPUT_QUIET ERROR_QUIET)
    if(ncs_mpl_rc EQUAL 0)
      set(NCS_PYTHON3_MATPLOTLIB "${candidate}")
    endif()
  endif()
endforeach()
if(NCS_PYTHON3_MATPLOTLIB)
  add_test(NAME report.run_and_sweep
           COMMAND ${NCS_PYTHON3_MATPLOTLIB} ${PROJECT_SOURCE_DIR}/tests/support/report_check.py
                   $<TARGET_FILE:ncs> ${CMAKE_CURRENT_BINARY_DIR}/runs/report
                   ${PROJECT_SOURCE_DIR}/scenarios/attacks/cart_pole_bias.toml)
  set_tests_properties(report.run_and_sweep PROPERTIES LABELS unit TIMEOUT 600)
else()
  message(WARNING "no python3 with matplotlib (Debian: python3-matplotlib): the ncs report "
                  "test is not registered")
endif()
# runs.parquet where pyarrow is importable (not a Debian package: pip's, in a venv with the
# system's matplotlib, passed as -DNCS_PYTHON3_PYARROW=PATH).
set(NCS_PYTHON3_PYARROW "" CACHE FILEPATH "A python3 with pyarrow and matplotlib (optional)")
if(NOT NCS_PYTHON3_PYARROW AND NCS_PYTHON3_MATPLOTLIB)
  execute_process(COMMAND "${NCS_PYTHON3_MATPLOTLIB}" -c "import pyarrow.parquet"
                  RESULT_VARIABLE ncs_pa_rc OUTPUT_QUIET ERROR_QUIET)
  if(ncs_pa_rc EQUAL 0)
    set(NCS_PYTHON3_PYARROW "${NCS_PYTHON3_MATPLOTLIB}")
  endif()
endif()
if(NCS_PYTHON3_PYARROW)
  add_test(NAME report.parquet
           COMMAND ${NCS_PYTHON3_PYARROW} ${PROJECT_SOURCE_DIR}/tests/support/parquet_check.py
                   ${PROJECT_BINARY_DIR}/share/ncs/ncs_report.py $<TARGET_FILE:ncs>
                   ${CMAKE_CURRENT_BINARY_DIR}/runs/parquet
                   ${PROJECT_SOURCE_DIR}/scenarios/attacks/cart_pole_bias.toml)
  set_tests_properties(report.parquet PROPERTIES LABELS unit TIMEOUT 600)
else()
  message(STATUS "no python3 with pyarrow: runs.parquet is not tested (ncs report writes "
                 "it where pyarrow is importable)")
endif()

# ncs sweep --slurm against a real single-node Slurm (munged, slurmctld, slurmd started by
# the test as root in a private network namespace); skipped (77) without root or Slurm.
add_test(NAME slurm.sweep_equals_local
         COMMAND ${PROJECT_SOURCE_DIR}/tests/support/slurm_sweep_check.sh $<TARGET_FILE:ncs>
                 ${CMAKE_CURRENT_BINARY_DIR}/runs/slurm
                 ${PROJECT_SOURCE_DIR}/scenarios/attacks/cart_pole_bias.toml)
set_tests_properties(slurm.sweep_equals_local PROPERTIES LABELS unit TIMEOUT 600
                     SKIP_RETURN_CODE 77)

# ncs_oracle_test(NAME SCRIPT LABEL label [TIMEOUT seconds] ARGS args...): runs
# tests/support/SCRIPT with ARGS under that python3.
function(ncs_oracle_test name script)
  cmake_parse_arguments(PARSE_ARGV 2 arg "" "LABEL;TIMEOUT" "ARGS")
  if(arg_UNPARSED_ARGUMENTS OR NOT arg_LABEL)
    message(FATAL_ERROR "ncs_oracle_test(${name}): LABEL is required, ARGS carries the arguments")
  endif()
  add_test(NAME ${name}
           COMMAND ${NCS_PYTHON3_SCIPY} ${PROJECT_SOURCE_DIR}/tests/support/${script} ${arg_ARGS})
  set(properties LABELS ${arg_LABEL})
  if(DEFINED arg_TIMEOUT)
    list(APPEND properties TIMEOUT ${arg_TIMEOUT})
  endif()
  set_tests_properties(${name} PROPERTIES ${properties})
endfunction()
if(NCS_PYTHON3_SCIPY)
  ncs_oracle_test(oracle.stationary_covariance estimation_oracle.py LABEL unit
                  ARGS lyapunov $<TARGET_FILE:ncs>)
  ncs_oracle_test(oracle.delayed_zoh delay_oracle.py LABEL unit
                  ARGS $<TARGET_FILE:delayed_zoh_dump>)
  ncs_oracle_test(experiment.sinopoli_critical_arrival estimation_oracle.py
                  LABEL experiment TIMEOUT 600 ARGS sinopoli $<TARGET_FILE:ncs>)
  ncs_oracle_test(experiment.schenato_critical_rates estimation_oracle.py
                  LABEL experiment TIMEOUT 600 ARGS schenato $<TARGET_FILE:ncs>)
  # The additive stealthy attack's reachable bound against an SOCP solved by scipy, and a
  # Monte Carlo through ncs sim of what it reaches with noise.
  ncs_oracle_test(oracle.stealthy_bound stealthy_oracle.py
                  LABEL unit TIMEOUT 300 ARGS bound $<TARGET_FILE:ncs>)
  ncs_oracle_test(experiment.stealthy_montecarlo stealthy_oracle.py
                  LABEL experiment TIMEOUT 600 ARGS montecarlo $<TARGET_FILE:ncs>)
else()
  message(WARNING "no python3 with numpy and scipy (Debian: python3-scipy): the oracle tests "
                  "of the stability basis and of Sinopoli's and Schenato's critical rates are not registered")
endif()
