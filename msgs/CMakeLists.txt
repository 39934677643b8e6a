# LCM message types: C++ headers (include/ncs/<type>.hpp) and, when python3 exists,
# Python modules (python/ncs/<type>.py) for decoding logs in tests and tools.
find_program(LCM_GEN lcm-gen REQUIRED)

file(GLOB NCS_LCM_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.lcm)
list(SORT NCS_LCM_FILES)

set(NCS_MSGS_INCLUDE_DIR ${CMAKE_CURRENT_BINARY_DIR}/include)
set(NCS_MSGS_HEADERS "")
set(NCS_MSGS_PY "")
foreach(file ${NCS_LCM_FILES})
  get_filename_component(type ${file} NAME_WE)
  list(APPEND NCS_MSGS_HEADERS ${NCS_MSGS_INCLUDE_DIR}/ncs/${type}.hpp)
  list(APPEND NCS_MSGS_PY ${CMAKE_CURRENT_BINARY_DIR}/python/ncs/${type}.py)
endforeach()

add_custom_command(
  OUTPUT ${NCS_MSGS_HEADERS}
  COMMAND ${LCM_GEN} -x --cpp-hpath ${NCS_MSGS_INCLUDE_DIR} ${NCS_LCM_FILES}
  COMMAND ${CMAKE_COMMAND} "-DHEADERS=${NCS_MSGS_HEADERS}" -P
          ${PROJECT_SOURCE_DIR}/cmake/patch_lcm_decoders.cmake
  DEPENDS ${NCS_LCM_FILES} ${PROJECT_SOURCE_DIR}/cmake/patch_lcm_decoders.cmake
  COMMENT "lcm-gen: C++ headers for msgs/*.lcm, string lengths bounded below"
  VERBATIM)
add_custom_target(ncs_msgs_cpp DEPENDS ${NCS_MSGS_HEADERS})

find_program(PYTHON3 python3)
if(PYTHON3)
  add_custom_command(
    OUTPUT ${NCS_MSGS_PY} ${CMAKE_CURRENT_BINARY_DIR}/python/ncs/__init__.py
    COMMAND ${LCM_GEN} -p --ppath ${CMAKE_CURRENT_BINARY_DIR}/python ${NCS_LCM_FILES}
    DEPENDS ${NCS_LCM_FILES}
    COMMENT "lcm-gen: Python modules for msgs/*.lcm"
    VERBATIM)
  add_custom_target(ncs_msgs_python ALL DEPENDS ${NCS_MSGS_PY})
  set(NCS_MSGS_PYTHON_DIR ${CMAKE_CURRENT_BINARY_DIR}/python CACHE INTERNAL
      "PYTHONPATH entry for the generated ncs LCM types")
endif()

# SYSTEM: the generated code is not ours and is not warning-clean.
add_library(ncs_msgs INTERFACE)
add_library(ncs::msgs ALIAS ncs_msgs)
target_include_directories(ncs_msgs SYSTEM INTERFACE $<BUILD_INTERFACE:${NCS_MSGS_INCLUDE_DIR}>)
target_link_libraries(ncs_msgs INTERFACE PkgConfig::LCM)
add_dependencies(ncs_msgs ncs_msgs_cpp)

# C types too: LCM's C log reader decodes the event log with them (tests/lcm/read_log.c).
set(NCS_MSGS_C_DIR ${CMAKE_CURRENT_BINARY_DIR}/c)
set(NCS_MSGS_C_SOURCES "")
foreach(file ${NCS_LCM_FILES})
  get_filename_component(type ${file} NAME_WE)
  list(APPEND NCS_MSGS_C_SOURCES ${NCS_MSGS_C_DIR}/ncs_${type}.c)
endforeach()
add_custom_command(
  OUTPUT ${NCS_MSGS_C_SOURCES}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${NCS_MSGS_C_DIR}
  COMMAND ${LCM_GEN} -c --c-cpath ${NCS_MSGS_C_DIR} --c-hpath ${NCS_MSGS_C_DIR} ${NCS_LCM_FILES}
  DEPENDS ${NCS_LCM_FILES}
  COMMENT "lcm-gen: C types for msgs/*.lcm"
  VERBATIM)
add_library(ncs_msgs_c STATIC ${NCS_MSGS_C_SOURCES})
add_library(ncs::msgs_c ALIAS ncs_msgs_c)
target_include_directories(ncs_msgs_c SYSTEM PUBLIC ${NCS_MSGS_C_DIR})
target_link_libraries(ncs_msgs_c PUBLIC PkgConfig::LCM)
