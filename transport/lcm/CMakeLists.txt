# ncs::lcm: the LCM bus (also the run's control plane), the translators between lcm-gen
# types and components' vectors, the "lcm" SampleChannel, and the control plane's
# authentication (a trailer with sender, sequence number and AES-CMAC tag).
add_library(ncs_lcm
  src/control_auth.cpp
  src/lcm_bus.cpp
  src/translators.cpp
  src/lcm_sample_channel.cpp
)
add_library(ncs::lcm ALIAS ncs_lcm)
target_include_directories(ncs_lcm PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(ncs_lcm
  PUBLIC ncs::transport ncs::msgs PkgConfig::LCM
  PRIVATE ncs::warnings fmt::fmt ncs_openssl_headers)
