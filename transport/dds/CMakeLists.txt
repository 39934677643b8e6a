# ncs::dds: SampleChannel over Cyclone DDS (C API), types from msgs/ncs.idl through idlc.
find_package(CycloneDDS 0.10 REQUIRED GLOBAL)  # GLOBAL: the genexes below are read in other directories

# Cyclone's headers without its library: ncs::dds opens libddsc on first use
# (src/cyclone_library.cpp), so the executables do not link it. A target that calls dds_*
# functions of its own, beyond those ncs::dds forwards, links CycloneDDS::ddsc itself.
add_library(ncs_cyclone_headers INTERFACE)
target_include_directories(ncs_cyclone_headers SYSTEM INTERFACE
  $<TARGET_PROPERTY:CycloneDDS::ddsc,INTERFACE_INCLUDE_DIRECTORIES>)
target_compile_definitions(ncs_cyclone_headers INTERFACE
  $<TARGET_PROPERTY:CycloneDDS::ddsc,INTERFACE_COMPILE_DEFINITIONS>)

# idlc output (ncs.c, ncs.h) lands in this directory's binary dir.
idlc_generate(TARGET ncs_dds_idl FILES ${PROJECT_SOURCE_DIR}/msgs/ncs.idl)
# Generated C, compiled once here; not warning-clean, so without ncs::warnings.
add_library(ncs_dds_types STATIC ${CMAKE_CURRENT_BINARY_DIR}/ncs.c)
add_dependencies(ncs_dds_types ncs_dds_idl_generate)
target_include_directories(ncs_dds_types SYSTEM PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(ncs_dds_types PUBLIC ncs_cyclone_headers)
set_target_properties(ncs_dds_types PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_library(ncs_dds
  src/cyclone_library.cpp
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
  PUBLIC ncs::lcm ncs::core ncs_cyclone_headers
  PRIVATE ncs_dds_types ncs::warnings fmt::fmt ncs_openssl_headers ${CMAKE_DL_LIBS})
target_compile_definitions(ncs_dds PRIVATE
  "NCS_CYCLONE_DDS_SONAME=\"$<TARGET_SONAME_FILE_NAME:CycloneDDS::ddsc>\"")
