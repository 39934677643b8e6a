# NCS_SANITIZE: AddressSanitizer + UndefinedBehaviorSanitizer on every C and C++ target
# (any undefined behaviour aborts: -fno-sanitize-recover). NCS_FUZZ: libFuzzer's coverage
# instrumentation on every target too, so the fuzz targets of tests/fuzz see inside the
# libraries they drive; Clang only (Debian: clang and libclang-rt-14-dev).
set(ncs_c_cxx "$<COMPILE_LANGUAGE:C,CXX>")
if(NCS_SANITIZE)
  add_compile_options("$<${ncs_c_cxx}:-fsanitize=address,undefined>"
                      "$<${ncs_c_cxx}:-fno-sanitize-recover=undefined>"
                      "$<${ncs_c_cxx}:-fno-omit-frame-pointer>")
  add_link_options(-fsanitize=address,undefined)
endif()

if(NCS_FUZZ)
  if(NOT NCS_SANITIZE)
    # The coverage hooks resolve to the sanitizer runtime, and fuzzing without ASan and
    # UBSan misses the errors it is for.
    message(FATAL_ERROR "NCS_FUZZ needs NCS_SANITIZE=ON")
  endif()
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "NCS_FUZZ needs Clang's libFuzzer, and the C++ compiler is "
                        "${CMAKE_CXX_COMPILER_ID}: configure with -DCMAKE_C_COMPILER=clang "
                        "-DCMAKE_CXX_COMPILER=clang++ (Debian: clang libclang-rt-14-dev)")
  endif()
  include(CheckCXXSourceCompiles)
  set(CMAKE_REQUIRED_LINK_OPTIONS -fsanitize=fuzzer)
  check_cxx_source_compiles([[
    #include <cstddef>
    #include <cstdint>
    extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t*, std::size_t) { return 0; }
  ]] NCS_HAVE_LIBFUZZER)
  unset(CMAKE_REQUIRED_LINK_OPTIONS)
  if(NOT NCS_HAVE_LIBFUZZER)
    message(FATAL_ERROR "NCS_FUZZ: ${CMAKE_CXX_COMPILER} cannot link -fsanitize=fuzzer "
                        "(Debian: install libclang-rt-14-dev, Clang's compiler-rt)")
  endif()
  add_compile_options("$<${ncs_c_cxx}:-fsanitize=fuzzer-no-link>")
endif()
