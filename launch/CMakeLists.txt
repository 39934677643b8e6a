# version.cpp: the project version and the git commit, refreshed on every build.
add_custom_target(ncs_version
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DVERSION=${PROJECT_VERSION}
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/version.cpp -P ${PROJECT_SOURCE_DIR}/cmake/write_version.cmake
  BYPRODUCTS ${CMAKE_CURRENT_BINARY_DIR}/version.cpp
  COMMENT "version.cpp: ncs ${PROJECT_VERSION} and the git commit")
find_package(Threads REQUIRED)  # parallel_for, the CSV writer thread
add_library(ncs_launch
  ${CMAKE_CURRENT_BINARY_DIR}/version.cpp
  src/evaluation.cpp
  src/detection_verdict.cpp
  src/parallel_for.cpp
  src/seed_sweep.cpp
  src/simulation.cpp
  src/run_recorder.cpp
  src/csv_row_writer.cpp
  src/design_report.cpp
  src/commands.cpp
  src/run.cpp
  src/run_isolation.cpp
  src/run_listener.cpp
  src/run_directory.cpp
  src/event_log.cpp
  src/run_hosts.cpp
  src/progress_line.cpp
  src/roc.cpp
  src/sweep.cpp
  src/experiments.cpp
)
add_library(ncs::launch ALIAS ncs_launch)
add_dependencies(ncs_launch ncs_version)
target_include_directories(ncs_launch PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(ncs_launch
  PUBLIC ncs::core ncs::plant ncs::estimator ncs::controller ncs::attacker nlohmann_json::nlohmann_json
  PRIVATE ncs::links ncs::transport ncs::vcan ncs::warnings fmt::fmt Boost::headers Threads::Threads)

add_executable(ncs src/main.cpp src/dbc_command.cpp src/report_command.cpp)
# `ncs report` runs this script from share/ncs beside bin/ (copied again when it changes).
configure_file(report/ncs_report.py ${PROJECT_BINARY_DIR}/share/ncs/ncs_report.py COPYONLY)
target_link_libraries(ncs PRIVATE ncs::launch ncs::can ncs::warnings CLI11::CLI11 fmt::fmt)

# `ncs vcan up|down`: a library of its own so the vcan tests create interfaces the same way.
add_library(ncs_vcan src/vcan.cpp)
add_library(ncs::vcan ALIAS ncs_vcan)
target_include_directories(ncs_vcan PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(ncs_vcan PRIVATE ncs::transport ncs::warnings fmt::fmt)
target_link_libraries(ncs PRIVATE ncs::vcan)
