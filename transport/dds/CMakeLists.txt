# ncs::dds: SampleChannel over Cyclone DDS (C API), types from msgs/ncs.idl through idlc.
find_package(CycloneDDS 0.10 REQUIRED)
find_package(OpenSSL 3 REQUIRED COMPONENTS Crypto)  # the throw-away DDS Security PKI

# idlc output (ncs.c, ncs.h) lands in this directory's binary dir.
idlc_generate(TARGET ncs_dds_idl FILES ${PROJECT_SOURCE_DIR}/msgs/ncs.idl)
# Generated C, compiled once here; not warning-clean, so without ncs::warnings.
add_library(ncs_dds_types STATIC ${CMAKE_CURRENT_BINARY_DIR}/ncs.c)
add_dependencies(ncs_dds_types ncs_dds_idl_generate)
target_include_directories(ncs_dds_types SYSTEM PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(ncs_dds_types PUBLIC CycloneDDS::ddsc)
set_target_properties(ncs_dds_types PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_library(ncs_dds
  src/entity.cpp
  src/config.cpp
  src/participant.cpp
  src/qos.cpp
  src/discovery.cpp
  src/sample_channel.cpp
  src/lcm_mirror.cpp
  src/hosts.cpp
  src/security.cpp
)
add_library(ncs::dds ALIAS ncs_dds)
target_include_directories(ncs_dds PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(ncs_dds
  PUBLIC ncs::lcm ncs::core CycloneDDS::ddsc
  PRIVATE ncs_dds_types ncs::warnings fmt::fmt OpenSSL::Crypto ${CMAKE_DL_LIBS})
