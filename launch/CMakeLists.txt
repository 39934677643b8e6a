add_library(ncs_launch
  src/evaluation.cpp
  src/simulation.cpp
  src/design_report.cpp
  src/commands.cpp
  src/run.cpp
  src/run_isolation.cpp
  src/experiments.cpp
)
add_library(ncs::launch ALIAS ncs_launch)
target_include_directories(ncs_launch PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(ncs_launch
  PUBLIC ncs::core ncs::plant ncs::estimator ncs::controller ncs::attacker nlohmann_json::nlohmann_json
  PRIVATE ncs::links ncs::vcan ncs::warnings fmt::fmt Boost::headers)

add_executable(ncs src/main.cpp src/dbc_command.cpp)
target_link_libraries(ncs PRIVATE ncs::launch ncs::can ncs::warnings CLI11::CLI11 fmt::fmt)

# `ncs vcan up|down`: a library of its own so the vcan tests create interfaces the same way.
add_library(ncs_vcan src/vcan.cpp)
add_library(ncs::vcan ALIAS ncs_vcan)
target_include_directories(ncs_vcan PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(ncs_vcan PRIVATE ncs::transport ncs::warnings fmt::fmt)
target_link_libraries(ncs PRIVATE ncs::vcan)
