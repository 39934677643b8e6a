# ncs_core_base: the code every part shares. ncs::core is what the parts link: the base
# plus every registered kind (plant/ adds its models), so whatever loads a scenario knows
# all of them.
add_library(ncs_core_base
  src/slicot.cpp
  src/state_space.cpp
  src/analysis.cpp
  src/design.cpp
  src/models.cpp
  src/random.cpp
  src/impaired_link.cpp
  src/latency_recorder.cpp
  src/registry.cpp
  src/scenario.cpp
  src/toml_text.cpp
  src/system_design.cpp
  src/design_codec.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/default_scenario.cpp
)
# toml++ from Debian's headers, its implementation built here rather than linked from
# libtomlplusplus.so, with std::from_chars for floats (src/toml_library.cpp says why). Every
# translation unit that includes toml.h sees the same settings through this target.
add_library(ncs_toml STATIC src/toml_library.cpp)
target_compile_definitions(ncs_toml PUBLIC TOML_HEADER_ONLY=0 TOML_FLOAT_CHARCONV=1)
target_include_directories(ncs_toml SYSTEM PUBLIC
  $<TARGET_PROPERTY:tomlplusplus::tomlplusplus,INTERFACE_INCLUDE_DIRECTORIES>)
target_compile_features(ncs_toml PUBLIC cxx_std_20)
set_target_properties(ncs_toml PROPERTIES POSITION_INDEPENDENT_CODE ON)
add_library(ncs::toml ALIAS ncs_toml)

add_library(ncs_core INTERFACE)
target_link_libraries(ncs_core INTERFACE ncs_core_base)
add_library(ncs::core ALIAS ncs_core)

# The built-in default scenario is the shipped cart-pole file, compiled in.
file(READ ${PROJECT_SOURCE_DIR}/scenarios/cart_pole.toml NCS_DEFAULT_SCENARIO)
configure_file(src/default_scenario.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/default_scenario.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
  ${PROJECT_SOURCE_DIR}/scenarios/cart_pole.toml)
target_include_directories(ncs_core_base PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
# toml++ and fmt are public: kinds read their own tables with ncs/core/table_reader.hpp.
target_link_libraries(ncs_core_base
  PUBLIC Eigen3::Eigen Boost::headers ncs::toml fmt::fmt
  PRIVATE ncs::warnings ${SLICOT_LIBRARY} LAPACK::LAPACK)
# SLICOT is Fortran; link its runtime explicitly for the static archive case.
target_link_libraries(ncs_core_base PRIVATE gfortran)
