# ncs::links: opens a loop link over its scenario transport, and the life cycle every
# ncs-* process shares (handshake, heartbeats, impaired sending, the thin main).
add_library(ncs_links
  src/links.cpp
  src/node.cpp
  src/node_main.cpp
)
add_library(ncs::links ALIAS ncs_links)
target_include_directories(ncs_links PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(ncs_links
  PUBLIC ncs::lcm ncs::can ncs::dds
  PRIVATE ncs::warnings fmt::fmt CLI11::CLI11)
