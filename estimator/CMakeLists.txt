add_library(ncs_estimator src/observer.cpp src/detectors.cpp src/estimator.cpp)
add_library(ncs::estimator ALIAS ncs_estimator)
target_include_directories(ncs_estimator PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(ncs_estimator PUBLIC ncs::core PRIVATE ncs::warnings fmt::fmt Boost::headers)
