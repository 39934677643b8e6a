add_library(ncs_plant src/plant_simulator.cpp)
add_library(ncs::plant ALIAS ncs_plant)
target_include_directories(ncs_plant PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(ncs_plant PUBLIC ncs::core PRIVATE ncs::warnings fmt::fmt)
