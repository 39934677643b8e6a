# Cyclone DDS: codec-free unit tests (config generation, QoS mapping) and `dds` tests, each
# test case in its own private network namespace (root only).
ncs_unit_test(test_dds_config test_dds_config.cpp)
# CycloneDDS::ddsc: the dds_qget_* calls that read back the QoS ncs::dds sets.
target_link_libraries(test_dds_config PRIVATE ncs::dds CycloneDDS::ddsc)

add_executable(test_dds_channel test_dds_channel.cpp)
# ncs_dds_types and CycloneDDS::ddsc: the IDL types' descriptors and the dds_* calls of the
# data-representation tests' own endpoints.
target_link_libraries(test_dds_channel
  PRIVATE ncs::warnings ncs::dds ncs_dds_types CycloneDDS::ddsc GTest::gtest_main)
gtest_discover_tests(test_dds_channel DISCOVERY_TIMEOUT 60 PROPERTIES LABELS dds
  SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")

# `ncs run` over DDS, end to end (real time, about 30 s in all).
add_executable(test_dds_run test_dds_run.cpp)
target_include_directories(test_dds_run PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(test_dds_run PRIVATE ncs::warnings ncs::transport GTest::gtest_main nlohmann_json::nlohmann_json)
target_compile_definitions(test_dds_run PRIVATE
  NCS_SOURCE_DIR="${PROJECT_SOURCE_DIR}" NCS_BINARY_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(test_dds_run ncs ncs-plant ncs-estimator ncs-controller ncs-attacker)
ncs_real_time_tests(test_dds_run dds 120)

# Hosts as network namespaces joined by veth pairs and a bridge (root, iproute2).
add_executable(test_dds_hosts test_dds_hosts.cpp)
target_link_libraries(test_dds_hosts PRIVATE ncs::warnings ncs::dds GTest::gtest_main)
gtest_discover_tests(test_dds_hosts DISCOVERY_TIMEOUT 60 PROPERTIES LABELS dds TIMEOUT 60
  SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")

# DDS Security with a throw-away PKI (OpenSSL's API), an intruder in another process.
add_executable(test_dds_security test_dds_security.cpp)
target_link_libraries(test_dds_security PRIVATE ncs::warnings ncs::dds GTest::gtest_main)
gtest_discover_tests(test_dds_security DISCOVERY_TIMEOUT 60 PROPERTIES LABELS dds TIMEOUT 60
  SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")

# `ncs run` with [hosts] (three host namespaces, LCM TTL 1 and DDS) and [dds] security
# (real time, about 70 s in all).
add_executable(test_dds_hosts_run test_dds_hosts_run.cpp)
target_link_libraries(test_dds_hosts_run PRIVATE ncs::warnings ncs::transport GTest::gtest_main nlohmann_json::nlohmann_json)
target_compile_definitions(test_dds_hosts_run PRIVATE
  NCS_SOURCE_DIR="${PROJECT_SOURCE_DIR}" NCS_BINARY_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(test_dds_hosts_run ncs ncs-plant ncs-estimator ncs-controller ncs-attacker)
ncs_real_time_tests(test_dds_hosts_run dds 120)

# The by-hand fallback for real hosts, on host namespaces, under a launcher that starts nothing.
add_executable(test_dds_manual_hosts test_dds_manual_hosts.cpp)
target_link_libraries(test_dds_manual_hosts PRIVATE ncs::warnings ncs::launch ncs::dds ncs::links GTest::gtest_main)
target_compile_definitions(test_dds_manual_hosts PRIVATE
  NCS_SOURCE_DIR="${PROJECT_SOURCE_DIR}" NCS_BINARY_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(test_dds_manual_hosts ncs-plant ncs-estimator ncs-controller ncs-attacker)
ncs_real_time_tests(test_dds_manual_hosts dds 90)
