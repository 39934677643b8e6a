# Fuzz targets (docs/fuzzing.md). Each target's LLVMFuzzerTestOneInput is built twice:
# - replay_<target> (any compiler, label `unit`): the seed corpus and every regression
#   input once each, without libFuzzer;
# - fuzz_<target> (-DNCS_FUZZ=ON, Clang's libFuzzer, label `fuzz`): the regression inputs,
#   then NCS_FUZZ_SECONDS of fuzzing from the corpus (tests/fuzz/run_fuzzer).
set(NCS_FUZZ_SECONDS 20 CACHE STRING "Seconds each fuzz target runs in the fuzz label")
set(NCS_FUZZ_DIR ${CMAKE_CURRENT_SOURCE_DIR})

add_executable(make_fuzz_corpus make_fuzz_corpus.cpp)
target_link_libraries(make_fuzz_corpus
  PRIVATE ncs::warnings ncs::can ncs::lcm ncs_dds_types CycloneDDS::ddsc fmt::fmt)
add_dependencies(label_unit make_fuzz_corpus)

# ncs_fuzz_target(NAME SOURCE LIBS... [DICT file] [MALLOC_LIMIT_MB mb]) for
# tests/fuzz/corpus/NAME.
function(ncs_fuzz_target name source)
  cmake_parse_arguments(arg "" "DICT;MALLOC_LIMIT_MB" "LIBS;SEEDS" ${ARGN})
  add_executable(replay_${name} ${source} replay_main.cpp)
  target_link_libraries(replay_${name} PRIVATE ncs::warnings ${arg_LIBS})
  target_compile_definitions(replay_${name} PRIVATE NCS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_test(NAME fuzz.replay.${name}
           COMMAND replay_${name} --accepted ${NCS_FUZZ_DIR}/corpus/${name}
                   ${NCS_FUZZ_DIR}/regressions/${name})
  # The generator's seeds, written now, are accepted by the decoders of this build.
  add_test(NAME fuzz.fresh_seeds.${name}
           COMMAND sh -c "dir=$(mktemp -d) && \"$0\" \"$dir\" >/dev/null && \"$1\" --accepted \"$dir/$2\"; rc=$?; rm -rf \"$dir\"; exit $rc"
                   $<TARGET_FILE:make_fuzz_corpus> $<TARGET_FILE:replay_${name}> ${name})
  set_tests_properties(fuzz.replay.${name} fuzz.fresh_seeds.${name} PROPERTIES LABELS unit)
  add_dependencies(label_unit replay_${name})
  if(NCS_FUZZ)
    add_executable(fuzz_${name} ${source})
    target_link_libraries(fuzz_${name} PRIVATE ncs::warnings ${arg_LIBS})
    target_compile_definitions(fuzz_${name} PRIVATE NCS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    set(extra "")
    if(arg_DICT)
      list(APPEND extra --dict ${NCS_FUZZ_DIR}/${arg_DICT})
    endif()
    if(arg_MALLOC_LIMIT_MB)
      list(APPEND extra --malloc-limit-mb ${arg_MALLOC_LIMIT_MB})
    endif()
    foreach(dir ${arg_SEEDS})
      list(APPEND extra --seeds ${dir})
    endforeach()
    add_test(NAME fuzz.${name}
             COMMAND ${NCS_FUZZ_DIR}/run_fuzzer $<TARGET_FILE:fuzz_${name}> ${name}
                     ${NCS_FUZZ_SECONDS} ${NCS_FUZZ_DIR}/corpus/${name}
                     ${NCS_FUZZ_DIR}/regressions/${name} ${CMAKE_CURRENT_BINARY_DIR}/findings
                     --generator $<TARGET_FILE:make_fuzz_corpus> ${extra})
    math(EXPR budget "${NCS_FUZZ_SECONDS} + 120")
    set_tests_properties(fuzz.${name} PROPERTIES LABELS fuzz TIMEOUT ${budget})
    add_dependencies(label_fuzz fuzz_${name} make_fuzz_corpus)
  endif()
endfunction()

ncs_fuzz_target(can_decoder fuzz_can_decoder.cpp LIBS ncs::can)
ncs_fuzz_target(lcm_messages fuzz_lcm_messages.cpp LIBS ncs::lcm)
ncs_fuzz_target(dds_sample fuzz_dds_sample.cpp LIBS ncs::dds ncs_dds_types CycloneDDS::ddsc DICT dds_sample.dict)
# Its inputs are a few kB and nothing is allocated before the bytes are there to fill it:
# one allocation of 64 MB would be a size taken on trust.
ncs_fuzz_target(design_bytes fuzz_design_bytes.cpp LIBS ncs::core ncs::estimator ncs::controller
                MALLOC_LIMIT_MB 64)
ncs_fuzz_target(scenario fuzz_scenario.cpp LIBS ncs::core DICT scenario.dict
                SEEDS ${PROJECT_SOURCE_DIR}/scenarios ${PROJECT_SOURCE_DIR}/tests/dds/scenarios
                      ${PROJECT_SOURCE_DIR}/tests/lcm/scenarios)
