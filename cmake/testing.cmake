# snake_rl_add_gtest: catkin_add_gtest with a time limit. catkin's gtest targets have none (their TIMEOUT
# argument is ignored), so a hung test would run into CI's wall instead of failing with its name. Here the
# binary runs under coreutils' timeout; one that is killed writes no result file, and catkin's run_tests then
# records a failure under the test's name ("Cannot find results").
set(SNAKE_RL_TEST_TIMEOUT 900 CACHE STRING "seconds a gtest binary may run before it is killed and fails")

function(snake_rl_add_gtest target)
  cmake_parse_arguments(ARG "" "TIMEOUT;WORKING_DIRECTORY" "" ${ARGN})
  set(limit ${SNAKE_RL_TEST_TIMEOUT})
  if(ARG_TIMEOUT)
    set(limit ${ARG_TIMEOUT})
  endif()
  catkin_add_executable_with_gtest(${target} ${ARG_UNPARSED_ARGUMENTS} EXCLUDE_FROM_ALL)
  if(TARGET ${target})
    add_dependencies(tests ${target})
    get_target_property(path ${target} RUNTIME_OUTPUT_DIRECTORY)
    set(results ${CATKIN_TEST_RESULTS_DIR}/${PROJECT_NAME}/gtest-${target}.xml)
    set(cmd "timeout --kill-after=10 ${limit} ${path}/${target} --gtest_output=xml:${results}")
    catkin_run_tests_target("gtest" ${target} "gtest-${target}.xml" COMMAND ${cmd} DEPENDENCIES ${target}
                            WORKING_DIRECTORY ${ARG_WORKING_DIRECTORY})
  endif()
endfunction()
