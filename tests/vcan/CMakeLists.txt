# Label `vcan`: on a real SocketCAN stack. Each gtest case is a ctest test run through
# vcan_case: natively when this host can create a vcan (`ip link add type vcan` in a private
# network namespace), otherwise it reports the case's result from one batched VM boot (the
# fixture vcan.vm, tests/vcan/vm/run_in_vm), so every case passes or fails on its own.
set(NCS_VCAN_RESULTS ${CMAKE_CURRENT_BINARY_DIR}/vm-results)
file(MAKE_DIRECTORY ${NCS_VCAN_RESULTS})

add_executable(test_vcan test_vcan.cpp)
target_link_libraries(test_vcan PRIVATE ncs::warnings ncs::can ncs::vcan ncs::links ncs::core nlohmann_json::nlohmann_json GTest::gtest_main)
target_compile_definitions(test_vcan PRIVATE
  NCS_SOURCE_DIR="${PROJECT_SOURCE_DIR}" NCS_BINARY_DIR="${PROJECT_BINARY_DIR}")
# NcsVcanUpDownCommand runs the real subcommand; Links/VcanFullLoop.* the processes.
add_dependencies(test_vcan ncs ncs-plant ncs-estimator ncs-controller)
set_target_properties(test_vcan PROPERTIES
  CROSSCOMPILING_EMULATOR "${CMAKE_CURRENT_SOURCE_DIR}/vcan_case;${NCS_VCAN_RESULTS}")
gtest_discover_tests(test_vcan TEST_PREFIX "vcan." DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS vcan FIXTURES_REQUIRED vcan_vm TIMEOUT 240
             SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")

# One VM boot for every vcan gtest case (a no-op where the host has CAN itself).
add_test(NAME vcan.vm
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/vcan_vm_batch ${NCS_VCAN_RESULTS}
          --keep ${PROJECT_BINARY_DIR} $<TARGET_FILE:test_vcan>)
set_tests_properties(vcan.vm PROPERTIES LABELS vcan FIXTURES_SETUP vcan_vm TIMEOUT 660 RUN_SERIAL TRUE)
