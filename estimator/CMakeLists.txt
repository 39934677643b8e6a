# Detectors, one file each, and their offline calibration. They register themselves in
# detector_registry() and nothing calls into their files, so, like plant/'s models, the
# archive is linked whole into ncs::core's interface: every scenario reader knows every
# detector. It needs only the core base and headers (observer.hpp's Innovation).
add_library(ncs_detectors
  src/detector.cpp
  src/residual_monitor.cpp
  src/detectors/arrival.cpp
  src/detectors/auth.cpp
  src/detectors/chi2.cpp
  src/detectors/cusum.cpp
  src/detectors/mewma.cpp
  src/detectors/sequence.cpp
  src/detectors/watermark.cpp
  src/detectors/window_chi2.cpp
  src/calibration/cusum_threshold.cpp
  src/calibration/dispersion.cpp
  src/calibration/mewma_threshold.cpp
)
target_include_directories(ncs_detectors PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(ncs_detectors
  PUBLIC ncs_core_base
  PRIVATE ncs::warnings fmt::fmt Boost::headers nlohmann_json::nlohmann_json)
target_link_libraries(ncs_core INTERFACE "$<LINK_LIBRARY:WHOLE_ARCHIVE,ncs_detectors>")

add_library(ncs_estimator src/observer.cpp src/estimator.cpp src/estimator_node_core.cpp)
add_library(ncs::estimator ALIAS ncs_estimator)
target_include_directories(ncs_estimator PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
# The core base, not ncs::core: the attack kinds in ncs::core's interface link this
# library, and ncs::core here would close a cycle. Its users link ncs::core themselves.
target_link_libraries(ncs_estimator
  PUBLIC ncs_core_base "$<LINK_LIBRARY:WHOLE_ARCHIVE,ncs_detectors>"
  PRIVATE ncs::warnings fmt::fmt Boost::headers)

add_library(ncs_estimator_node src/estimator_node.cpp)
add_library(ncs::estimator_node ALIAS ncs_estimator_node)
target_link_libraries(ncs_estimator_node PUBLIC ncs::estimator ncs::links PRIVATE ncs::warnings)
add_executable(ncs-estimator src/main.cpp)
target_link_libraries(ncs-estimator PRIVATE ncs::estimator_node ncs::warnings)
