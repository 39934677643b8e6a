add_library(ncs_launch
  src/evaluation.cpp
  src/simulation.cpp
  src/design_report.cpp
  src/commands.cpp
  src/run.cpp
  src/run_isolation.cpp
)
add_library(ncs::launch ALIAS ncs_launch)
target_include_directories(ncs_launch PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(ncs_launch
  PUBLIC ncs::core ncs::plant ncs::estimator ncs::controller nlohmann_json::nlohmann_json
  PRIVATE ncs::transport ncs::warnings fmt::fmt Boost::headers)

add_executable(ncs src/main.cpp)
target_link_libraries(ncs PRIVATE ncs::launch ncs::warnings CLI11::CLI11)
