# Regenerates the results table and fails, with the command to fix it, when the
# committed docs/results.md differs from what the scenarios produce.
execute_process(COMMAND ${NCS} experiments scenarios/attacks --markdown ${GENERATED} -q
                RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "ncs experiments failed (exit ${rc}): an experiment missed its [expect]")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} -E compare_files ${GENERATED} ${COMMITTED}
                RESULT_VARIABLE differ)
if(NOT differ EQUAL 0)
  message(FATAL_ERROR "docs/results.md is not what the scenarios produce; regenerate it with\n"
                      "  build/bin/ncs experiments scenarios/attacks --markdown docs/results.md\n"
                      "(generated copy: ${GENERATED})")
endif()
