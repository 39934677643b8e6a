cmake_minimum_required(VERSION 3.25)
project(ncs_testbed VERSION 0.1.0 LANGUAGES C CXX Fortran)

# Fortran is enabled only so CMake knows how to link gfortran's runtime for SLICOT.
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(NCS_WERROR "Treat compiler warnings as errors (on in CI)" OFF)
option(NCS_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(NCS_FUZZ "Build the libFuzzer targets of tests/fuzz and the fuzz label (Clang)" OFF)
option(NCS_SPLIT_DWARF "Keep debug info in a .dwo beside each object, not in every executable"
       ON)
option(BUILD_TESTING "Build the tests" ON)
option(NCS_BUILD_BENCH "Build the benchmarks in bench/" ON)
option(NCS_NATIVE "Tune for this machine's CPU (-O3 -march=native): local builds only, the \
binaries may not run on another CPU and results may differ in the last bits (FMA)" OFF)

include(GNUInstallDirs)
# All executables side by side: `ncs run` starts ncs-plant & co. from its own folder.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
# About 60 executables link the same static libraries: with -g each carried its own copy of
# their debug information (11 GB for the tree). Split DWARF leaves it once, in the objects'
# .dwo files, where gdb finds it; what stays in the executables (line tables and the name
# index split DWARF adds) is compressed. The sanitizer tree keeps its line tables in the
# binaries for the sanitizers' stack traces.
if(NCS_SPLIT_DWARF AND NOT NCS_SANITIZE)
  add_compile_options($<$<COMPILE_LANGUAGE:C,CXX>:-gsplit-dwarf>)
  add_link_options(-Wl,--compress-debug-sections=zlib)
endif()

# A local build tuned for its own CPU. Not the default: bench_sim measured the project's
# loop no faster with -O3 -march=native than with -O2 (1155 against 1154 ns per sample, the
# cart-pole; -O3 alone 1207), while the hand-written fixed-size reference gains 1.7×.
if(NCS_NATIVE)
  add_compile_options("$<$<COMPILE_LANGUAGE:C,CXX>:-march=native>"
                      "$<$<AND:$<COMPILE_LANGUAGE:C,CXX>,$<CONFIG:Release,RelWithDebInfo>>:-O3>")
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Boost 1.74 REQUIRED)            # Boost.Math is header-only
find_package(tomlplusplus 3 REQUIRED)
find_package(CLI11 2 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(fmt REQUIRED)
find_package(LAPACK REQUIRED)                # pulls BLAS as well
find_library(SLICOT_LIBRARY NAMES slicot REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LCM REQUIRED IMPORTED_TARGET lcm)
# rtnetlink (links, addresses, routes, in any namespace) through one library, libnl-route-3.
pkg_check_modules(NL REQUIRED IMPORTED_TARGET libnl-route-3.0)

# Warnings for project targets only (dependencies are included as SYSTEM).
add_library(ncs_warnings INTERFACE)
target_compile_options(ncs_warnings INTERFACE
  $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
   -Woverloaded-virtual -Wimplicit-fallthrough -Wformat=2>
  $<$<AND:$<COMPILE_LANGUAGE:CXX>,$<BOOL:${NCS_WERROR}>>:-Werror>)
add_library(ncs::warnings ALIAS ncs_warnings)

include(ncs_sanitizers)

add_subdirectory(msgs)
add_subdirectory(core)
add_subdirectory(transport)
add_subdirectory(plant)
add_subdirectory(estimator)
add_subdirectory(controller)
add_subdirectory(attacker)
add_subdirectory(launch)

if(BUILD_TESTING)
  enable_testing()
  add_subdirectory(tests)
endif()
if(NCS_BUILD_BENCH)
  add_subdirectory(bench)
endif()
