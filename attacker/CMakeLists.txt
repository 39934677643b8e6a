# ncs::attacker: the attack library (components on vectors, same code in ncs sim and ncs run).
add_library(ncs_attacker src/attacker.cpp src/attacker_node_core.cpp)
add_library(ncs::attacker ALIAS ncs_attacker)
target_include_directories(ncs_attacker PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(ncs_attacker PUBLIC ncs::core ncs::estimator PRIVATE ncs::warnings fmt::fmt)

# The process: the attacker between the links it sits on.
add_library(ncs_attacker_node src/attacker_node.cpp)
add_library(ncs::attacker_node ALIAS ncs_attacker_node)
target_link_libraries(ncs_attacker_node PUBLIC ncs::attacker ncs::links PRIVATE ncs::warnings)
add_executable(ncs-attacker src/main.cpp)
target_link_libraries(ncs-attacker PRIVATE ncs::attacker_node ncs::warnings)
