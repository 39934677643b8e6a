# ncs::can without a kernel CAN stack: codec, CRC, AES-CMAC, SecOC, bit timing, scenario keys.
ncs_unit_test(test_can_codec test_can_codec.cpp)
target_link_libraries(test_can_codec PRIVATE ncs::can)
ncs_unit_test(test_can_crypto test_can_crypto.cpp)
target_link_libraries(test_can_crypto PRIVATE ncs::can)
ncs_unit_test(test_can_bit_timing test_can_bit_timing.cpp)
target_link_libraries(test_can_bit_timing PRIVATE ncs::can)
ncs_unit_test(test_can_dbc test_can_dbc.cpp)
target_link_libraries(test_can_dbc PRIVATE ncs::can fmt::fmt)
ncs_unit_test(test_can_scenario test_can_scenario.cpp)
target_link_libraries(test_can_scenario PRIVATE ncs::core)

# The `vcan` label (real SocketCAN, natively or in a VM) lives beside these unit tests.
add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/../vcan ${CMAKE_CURRENT_BINARY_DIR}/../vcan)
