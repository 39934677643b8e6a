# ncs::can: the CAN wire format (codec, E2E CRC, SecOC over ncs::transport's AES-CMAC), the frame bit-time model,
# a SocketCAN socket and the SampleChannel over it.
add_library(ncs_can
  src/crc8.cpp
  src/bit_timing.cpp
  src/codec.cpp
  src/can_socket.cpp
  src/can_sample_channel.cpp
  src/dbc.cpp
)
add_library(ncs::can ALIAS ncs_can)
target_include_directories(ncs_can PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(ncs_can
  PUBLIC ncs::transport ncs::core
  PRIVATE ncs::warnings fmt::fmt Boost::headers)
