add_library(ncs_plant src/plant_simulator.cpp src/plant_node_core.cpp)
add_library(ncs::plant ALIAS ncs_plant)
target_include_directories(ncs_plant PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(ncs_plant PUBLIC ncs::core PRIVATE ncs::warnings fmt::fmt)

# The process: the simulator behind LCM (components never see wire types; the node does).
add_library(ncs_plant_node src/plant_node.cpp)
add_library(ncs::plant_node ALIAS ncs_plant_node)
target_link_libraries(ncs_plant_node PUBLIC ncs::plant ncs::links PRIVATE ncs::warnings)
add_executable(ncs-plant src/main.cpp)
target_link_libraries(ncs-plant PRIVATE ncs::plant_node ncs::warnings)
