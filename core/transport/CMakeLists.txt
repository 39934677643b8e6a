# ncs::transport: event loop, LCM bus, private network namespace for tests and `ncs run`.
add_library(ncs_transport
  src/file_descriptor.cpp
  src/event_loop.cpp
  src/lcm_bus.cpp
  src/netns.cpp
  src/translators.cpp
  src/node.cpp
  src/node_main.cpp
)
add_library(ncs::transport ALIAS ncs_transport)
target_include_directories(ncs_transport PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(ncs_transport
  PUBLIC ncs::msgs PkgConfig::LCM ncs::core
  PRIVATE ncs::warnings fmt::fmt CLI11::CLI11)

# ncs::links: opens a loop link over its scenario transport. Kept apart from
# ncs::transport so the CAN and DDS libraries can build on ncs::transport and still be
# reachable from the one factory the nodes call.
add_library(ncs_links src/sample_channel.cpp)
add_library(ncs::links ALIAS ncs_links)
target_link_libraries(ncs_links PUBLIC ncs::transport PRIVATE ncs::warnings fmt::fmt)
