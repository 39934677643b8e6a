# The link layer. ncs::transport is the base every transport builds on (event loop, RAII
# descriptors, network namespaces, the SampleChannel interface); each transport has its
# own folder; ncs::links (the factory and the process node) sits above them all, so no
# transport reaches back.
find_package(OpenSSL 3 REQUIRED COMPONENTS Crypto)
# OpenSSL's headers without its library: src/openssl_library.cpp opens libcrypto on first
# use, so the executables do not link it (a target calling more of OpenSSL links
# OpenSSL::Crypto itself).
add_library(ncs_openssl_headers INTERFACE)
target_include_directories(ncs_openssl_headers SYSTEM INTERFACE ${OPENSSL_INCLUDE_DIR})

add_library(ncs_transport
  src/aes_cmac.cpp
  src/openssl_library.cpp
  src/shared_library.cpp
  src/file_descriptor.cpp
  src/sealed_memory_file.cpp
  src/child_process.cpp
  src/event_loop.cpp
  src/run_clock.cpp
  src/netns.cpp
  src/netlink.cpp
  src/sample_channel.cpp
)
add_library(ncs::transport ALIAS ncs_transport)
target_include_directories(ncs_transport PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(ncs_transport
  PUBLIC ncs::core
  PRIVATE ncs::warnings fmt::fmt PkgConfig::NL ncs_openssl_headers ${CMAKE_DL_LIBS})

add_subdirectory(lcm)
add_subdirectory(can)
add_subdirectory(dds)
add_subdirectory(links)
