add_library(ncs_estimator src/observer.cpp src/detectors.cpp src/estimator.cpp
  src/estimator_node_core.cpp)
add_library(ncs::estimator ALIAS ncs_estimator)
target_include_directories(ncs_estimator PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(ncs_estimator PUBLIC ncs::core PRIVATE ncs::warnings fmt::fmt Boost::headers)

add_library(ncs_estimator_node src/estimator_node.cpp)
add_library(ncs::estimator_node ALIAS ncs_estimator_node)
target_link_libraries(ncs_estimator_node PUBLIC ncs::estimator ncs::links PRIVATE ncs::warnings)
add_executable(ncs-estimator src/main.cpp)
target_link_libraries(ncs-estimator PRIVATE ncs::estimator_node ncs::warnings)
