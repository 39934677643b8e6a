# Plant models, one file each, registering themselves in model_registry(). Nothing calls
# into these files, so a plain static archive would lose them at link time: they are
# linked whole into ncs::core's interface, so every target that loads a scenario (every
# process, `ncs`, the tests) has all models without naming them. The archive links only
# the core base, so it stays outside any link cycle (a cycle would repeat it, and a whole
# archive twice registers each model twice).
add_library(ncs_plant_models
  src/models/cart_pole.cpp
  src/models/dc_motor.cpp
  src/models/double_integrator.cpp
  src/models/linear.cpp
  src/models/quadruple_tank.cpp
)
target_link_libraries(ncs_plant_models PUBLIC ncs_core_base PRIVATE ncs::warnings)
target_link_libraries(ncs_core INTERFACE "$<LINK_LIBRARY:WHOLE_ARCHIVE,ncs_plant_models>")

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
