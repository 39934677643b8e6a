add_library(ncs_controller src/state_feedback.cpp)
add_library(ncs::controller ALIAS ncs_controller)
target_include_directories(ncs_controller PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(ncs_controller PUBLIC ncs::core PRIVATE ncs::warnings)
