# Regenerates the results page (the campaigns of every attack scenario, 100 seeds each,
# about 30 s on two cores) and fails, with the command to fix it, when the committed
# docs/results.md differs from what the scenarios produce. The last section, "Claims over
# seeds", takes 100 seeds of every shipped scenario (minutes): it is compared only for
# being there, from a 100-seed run, with every scenario's claims holding; the
# experiment.seeds.* tests check 20 seeds of each scenario.
# The sanitizer tree (ROWS_ONLY) runs the same code on CAMPAIGN_SEEDS seeds: 100 seeds under
# ASan took 13 minutes, most of CI's sanitizer phase. Its figures differ from the page and its
# 95 % claims cannot hold on a few seeds (exit 1), so it checks that nothing aborted (the
# sanitizers exit with their own codes, set by the test) and that the page has the same
# sections and attack x detector rows. The main tree compares the page byte for byte.
file(REMOVE ${GENERATED})
set(seed_options)
if(ROWS_ONLY)
  set(seed_options --campaign-seeds ${CAMPAIGN_SEEDS})
endif()
execute_process(COMMAND ${NCS} experiments scenarios/attacks --markdown ${GENERATED} -q
                        --campaign-dir ${CAMPAIGNS} ${seed_options}
                RESULT_VARIABLE rc)
if(ROWS_ONLY AND rc EQUAL 1)
  set(rc 0)
endif()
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
# A page's section titles and the first four cells (scenario, attack, alpha, detector) of
# each row of its attack x detector table, the cells no seed count changes.
function(page_skeleton text out)
  string(REGEX MATCHALL "\n## [^\n]*" lines "${text}")
  string(FIND "${text}" "\n## Attack × detector" from)
  if(from EQUAL -1)
    set(${out} "" PARENT_SCOPE)
    return()
  endif()
  math(EXPR from "${from} + 1")
  string(SUBSTRING "${text}" ${from} -1 table)
  string(FIND "${table}" "\n## " to)
  string(SUBSTRING "${table}" 0 ${to} table)
  string(REGEX MATCHALL "\n\\| [^|]*\\| [^|]*\\| [^|]*\\| [^|]*\\|" rows "${table}")
  set(${out} "${lines};${rows}" PARENT_SCOPE)
endfunction()
if(ROWS_ONLY)
  page_skeleton("${committed_runs}" want)
  page_skeleton("${generated}" got)
  if(NOT want)
    message(FATAL_ERROR "docs/results.md: no sections or rows found")
  endif()
  if(NOT want STREQUAL got)
    message(FATAL_ERROR "ncs experiments --campaign-seeds ${CAMPAIGN_SEEDS} wrote other sections "
                        "or rows than docs/results.md (generated copy: ${GENERATED})")
  endif()
elseif(NOT committed_runs STREQUAL generated)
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
