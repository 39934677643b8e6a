# Label `experiment`: the attack/detection experiments of scenarios/attacks/.
# Virtual time for the statistics (each scenario's [expect] block), the generated
# results table, and a few multi-process runs that show the same results hold between
# processes.
file(GLOB NCS_ATTACK_SCENARIOS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/scenarios/attacks/*.toml)
foreach(file ${NCS_ATTACK_SCENARIOS})
  get_filename_component(stem ${file} NAME_WE)
  add_test(NAME experiment.sim.${stem}
           COMMAND ncs sim ${file} --force --out ${CMAKE_CURRENT_BINARY_DIR}/runs/${stem} -q)
  add_test(NAME experiment.design.${stem} COMMAND ncs design ${file} --json)
  set_tests_properties(experiment.sim.${stem} experiment.design.${stem}
                       PROPERTIES LABELS experiment)
endforeach()

# Every shipped scenario's claims over 20 seeds (ncs sim --seeds): a claim that holds only
# for the shipped seed fails here. docs/results.md has the 100-seed figures.
file(GLOB NCS_SHIPPED_SCENARIOS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/scenarios/*.toml
     ${PROJECT_SOURCE_DIR}/scenarios/attacks/*.toml)
foreach(file ${NCS_SHIPPED_SCENARIOS})
  get_filename_component(stem ${file} NAME_WE)
  add_test(NAME experiment.seeds.${stem} COMMAND ncs sim ${file} --seeds 20 --jobs 2 -q)
  set_tests_properties(experiment.seeds.${stem} PROPERTIES LABELS experiment)
endforeach()

# docs/results.md is what `ncs experiments` writes, byte for byte: regenerate, compare.
add_test(NAME experiment.results_table_is_current
         COMMAND ${CMAKE_COMMAND} -DNCS=$<TARGET_FILE:ncs>
                 -DGENERATED=${CMAKE_CURRENT_BINARY_DIR}/results.md
                 -DCOMMITTED=${PROJECT_SOURCE_DIR}/docs/results.md
                 -DPROJECT_DOCS=${PROJECT_SOURCE_DIR}/docs
                 -DCAMPAIGNS=${CMAKE_CURRENT_BINARY_DIR}/campaigns
                 -DPROJECT_README=${PROJECT_SOURCE_DIR}/README.md
                 -DROWS_ONLY=${NCS_SANITIZE} -DCAMPAIGN_SEEDS=10
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_results.cmake
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(experiment.results_table_is_current PROPERTIES LABELS experiment)
if(NCS_SANITIZE)
  # Exit 1 is a missed claim on 10 seeds there; a sanitizer's report must not look like one.
  set_tests_properties(experiment.results_table_is_current PROPERTIES ENVIRONMENT_MODIFICATION
    "ASAN_OPTIONS=string_append::exitcode=86;UBSAN_OPTIONS=string_append::exitcode=87")
endif()

add_executable(test_experiments test_experiments.cpp)
target_include_directories(test_experiments PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(test_experiments PRIVATE ncs::warnings ncs::launch ncs::transport GTest::gtest_main
                      nlohmann_json::nlohmann_json)
target_compile_definitions(test_experiments PRIVATE NCS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           NCS_BINARY_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(test_experiments ncs ncs-plant ncs-estimator ncs-controller ncs-attacker)
add_dependencies(label_experiment test_experiments)
ncs_real_time_tests(test_experiments experiment 120)
