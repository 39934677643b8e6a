# Attack kinds, one file each, registering themselves (options, checks and behaviour) in
# attack_registry(). Like plant/'s models, nothing calls into their files, so the archive
# is linked whole into ncs::core's interface: every scenario reader knows every attack.
# It links the core base and the estimator (takeover and surge run their own estimator
# copy), never ncs::core itself, which would make a cycle.
add_library(ncs_attacks
  src/attacks/bias.cpp
  src/attacks/covert.cpp
  src/attacks/delay.cpp
  src/attacks/dos.cpp
  src/attacks/ramp.cpp
  src/attacks/replay.cpp
  src/attacks/shaping.cpp
  src/attacks/stealthy.cpp
  src/attacks/surge.cpp
  src/attacks/takeover.cpp
  src/attacks/zero_dynamics.cpp
)
target_include_directories(ncs_attacks PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(ncs_attacks PUBLIC ncs_core_base ncs_estimator
  PRIVATE ncs::warnings fmt::fmt Boost::headers)
target_link_libraries(ncs_core INTERFACE "$<LINK_LIBRARY:WHOLE_ARCHIVE,ncs_attacks>")

# ncs::attacker: the attack library (components on vectors, same code in ncs sim and ncs run).
add_library(ncs_attacker src/attacker.cpp src/attacker_node_core.cpp)
add_library(ncs::attacker ALIAS ncs_attacker)
target_include_directories(ncs_attacker PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(ncs_attacker
  PUBLIC ncs::core ncs::estimator
  PRIVATE ncs::warnings fmt::fmt)

# The process: the attacker between the links it sits on.
add_library(ncs_attacker_node src/attacker_node.cpp)
add_library(ncs::attacker_node ALIAS ncs_attacker_node)
target_link_libraries(ncs_attacker_node PUBLIC ncs::attacker ncs::links PRIVATE ncs::warnings)
add_executable(ncs-attacker src/main.cpp)
target_link_libraries(ncs-attacker PRIVATE ncs::attacker_node ncs::warnings)
