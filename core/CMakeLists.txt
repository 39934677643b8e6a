add_library(ncs_core
  src/slicot.cpp
  src/state_space.cpp
  src/analysis.cpp
  src/design.cpp
  src/models.cpp
  src/random.cpp
  src/impaired_link.cpp
  src/scenario.cpp
  src/system_design.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/default_scenario.cpp
)
add_library(ncs::core ALIAS ncs_core)

# The built-in default scenario is the shipped cart-pole file, compiled in.
file(READ ${PROJECT_SOURCE_DIR}/scenarios/cart_pole.toml NCS_DEFAULT_SCENARIO)
configure_file(src/default_scenario.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/default_scenario.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
  ${PROJECT_SOURCE_DIR}/scenarios/cart_pole.toml)
target_include_directories(ncs_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(ncs_core
  PUBLIC Eigen3::Eigen Boost::headers
  PRIVATE ncs::warnings tomlplusplus::tomlplusplus fmt::fmt
          ${SLICOT_LIBRARY} LAPACK::LAPACK)
# SLICOT is Fortran; link its runtime explicitly for the static archive case.
target_link_libraries(ncs_core PRIVATE gfortran)
