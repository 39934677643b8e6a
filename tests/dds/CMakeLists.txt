# Cyclone DDS: codec-free unit tests (config generation, QoS mapping) and `dds` tests, each
# test case in its own private network namespace (root only).
ncs_unit_test(test_dds_config test_dds_config.cpp)
target_link_libraries(test_dds_config PRIVATE ncs::dds)

add_executable(test_dds_channel test_dds_channel.cpp)
target_link_libraries(test_dds_channel PRIVATE ncs::warnings ncs::dds GTest::gtest_main)
gtest_discover_tests(test_dds_channel PROPERTIES LABELS dds DISCOVERY_TIMEOUT 60
  SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
