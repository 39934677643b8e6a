# Regenerates the results page (the campaigns of every attack scenario, 100 seeds each,
# about 30 s on two cores) and fails, with the command to fix it, when the committed
# docs/results.md differs from what the scenarios produce. The last section, "Claims over
# seeds", takes 100 seeds of every shipped scenario (minutes): it is compared only for
# being there, from a 100-seed run, with every scenario's claims holding; the
# experiment.seeds.* tests check 20 seeds of each scenario.
execute_process(COMMAND ${NCS} experiments scenarios/attacks --markdown ${GENERATED} -q
                        --campaign-dir ${CAMPAIGNS}
                RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "ncs experiments failed (exit ${rc}): an experiment missed its [expect]")
endif()
string(CONCAT fix "regenerate it with\n"
        "  build/bin/ncs experiments scenarios/attacks --seeds 100 --seed-dir scenarios -j 2 "
        "--markdown docs/results.md")
file(READ ${COMMITTED} committed)
file(READ ${GENERATED} generated)
string(FIND "${committed}" "\n## Claims over seeds" at)
if(at EQUAL -1)
  message(FATAL_ERROR "docs/results.md has no \"Claims over seeds\" section; ${fix}")
endif()
string(SUBSTRING "${committed}" 0 ${at} committed_runs)
if(NOT committed_runs STREQUAL generated)
  message(FATAL_ERROR "docs/results.md is not what the scenarios produce; ${fix}\n"
                      "(generated copy: ${GENERATED})")
endif()
# Every figure the page links is in the repository.
# (Without the link's "]": CMake does not split a list inside square brackets.)
string(REGEX MATCHALL "\\(figures/[^)]+\\)" links "${committed_runs}")
foreach(link IN LISTS links)
  string(REGEX REPLACE "^\\((.*)\\)$" "\\1" figure "${link}")
  if(NOT EXISTS "${PROJECT_DOCS}/${figure}")
    message(FATAL_ERROR "docs/results.md links docs/${figure}, which is not there; draw it with "
                        "the loop the page gives under its sweeps")
  endif()
endforeach()
string(SUBSTRING "${committed}" ${at} -1 seeds)
if(NOT seeds MATCHES "--seeds 100 ")
  message(FATAL_ERROR "docs/results.md: the seed section is not from 100 seeds; ${fix}")
endif()
if(seeds MATCHES "\\| NO \\|")
  message(FATAL_ERROR "docs/results.md: a scenario's claims do not hold over the seeds")
endif()
# The README quotes docs/results.md instead of restating it: every line between its
# "quoted from docs/results.md" markers must be in docs/results.md as it is.
file(READ ${PROJECT_README} readme)
string(REGEX MATCHALL "<!-- quoted from docs/results.md -->[^<]*<!-- end of quote -->"
       quotes "${readme}")
if(NOT quotes)
  message(FATAL_ERROR "README.md quotes nothing from docs/results.md")
endif()
foreach(quote IN LISTS quotes)
  string(REPLACE "<!-- quoted from docs/results.md -->" "" quote "${quote}")
  string(REPLACE "<!-- end of quote -->" "" quote "${quote}")
  string(REPLACE "\n" ";" lines "${quote}")
  foreach(line IN LISTS lines)
    if(line STREQUAL "")
      continue()
    endif()
    string(FIND "${committed}" "${line}\n" found)
    if(found EQUAL -1)
      message(FATAL_ERROR "README.md quotes a line that docs/results.md does not have:\n"
                          "  ${line}\nCopy the current row from docs/results.md.")
    endif()
  endforeach()
endforeach()
