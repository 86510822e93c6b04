cmake_minimum_required(VERSION 3.16)
project(snake_rl CXX)

# Everything here is timed or trained: Release unless the user asks otherwise.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

# Portable by default: the layers are compiled for the target's baseline (x86-64: SSE2, no -march flag), so a
# binary runs on any CPU of its architecture. The float network kernels reach the FMA peak anyway: their AVX2
# and AVX-512 versions are compiled per file with their own flags (below) and chosen at run time from the CPU
# (include/snake_rl/nn/simd.h; SNAKE_RL_SIMD=generic|avx2|avx512 overrides). SNAKE_RL_NATIVE=ON compiles
# everything for the build machine (-march=native): a little faster outside the kernels, and SIGILL on an
# older CPU.
option(SNAKE_RL_NATIVE "Optimize everything for the build machine's CPU (-march=native); not portable" OFF)
option(SNAKE_RL_BUILD_BENCHMARKS "Build the benchmarks in bench/" ON)

# rosrun skips everything below <package>/build/, so a devel space inside the repository's own build/ would
# hide the executables from `rosrun snake_rl ...`. That build dir puts its devel space beside it instead, as a
# catkin workspace does (build/ and devel/; scripts/common.sh: snake_rl_devel). Other build dirs keep theirs
# inside, and a catkin workspace sets CATKIN_DEVEL_PREFIX itself.
if(NOT DEFINED CATKIN_DEVEL_PREFIX AND CMAKE_BINARY_DIR STREQUAL "${PROJECT_SOURCE_DIR}/build")
  set(CATKIN_DEVEL_PREFIX "${PROJECT_SOURCE_DIR}/devel")
endif()
find_package(catkin REQUIRED COMPONENTS roscpp std_msgs std_srvs sensor_msgs nav_msgs geometry_msgs tf2_ros
  visualization_msgs message_generation)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
# Debian's mujocoConfig.cmake names /usr/include/libqhull_r/ as an include path, which exists only with
# libqhull-dev; we need just the header and the library, so we find those directly.
find_path(MUJOCO_INCLUDE_DIR mujoco/mujoco.h REQUIRED)
find_library(MUJOCO_LIBRARY mujoco REQUIRED)
add_library(snake_rl_mujoco INTERFACE)
target_include_directories(snake_rl_mujoco INTERFACE ${MUJOCO_INCLUDE_DIR})
target_link_libraries(snake_rl_mujoco INTERFACE ${MUJOCO_LIBRARY})
find_package(urdfdom REQUIRED)
find_package(yaml-cpp REQUIRED)

include(cmake/ros_interface.cmake)

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES snake_rl_common snake_rl_nn snake_rl_env snake_rl_rl snake_rl_train
  CATKIN_DEPENDS roscpp std_msgs std_srvs sensor_msgs nav_msgs geometry_msgs tf2_ros visualization_msgs message_runtime
)

# GCC 12 reports false maybe-uninitialized warnings inside its own AVX-512 intrinsics headers under Eigen.
set(SNAKE_RL_WARNINGS -Wall -Wextra -Wno-unused-parameter -Wno-maybe-uninitialized)
set(SNAKE_RL_OPT)
if(SNAKE_RL_NATIVE)
  list(APPEND SNAKE_RL_OPT -march=native)
endif()

# The SIMD kernel files' own flags (x86-64 targets with GCC or Clang only; elsewhere those files compile to
# stubs and the generic path runs). src/nn/simd.cpp checks every feature named here on the CPU before it uses
# a file's kernels, so a flag added here needs its __builtin_cpu_supports check there.
set(SNAKE_RL_X86_64 OFF)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64|x64)$" AND CMAKE_SIZEOF_VOID_P EQUAL 8
   AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang|IntelLLVM")
  set(SNAKE_RL_X86_64 ON)
endif()
set(SNAKE_RL_AVX2_FLAGS -mavx -mavx2 -mfma)
set(SNAKE_RL_AVX512_FLAGS -mavx -mavx2 -mfma -mavx512f -mavx512dq -mavx512bw -mavx512vl)
if(SNAKE_RL_X86_64)
  set_source_files_properties(${PROJECT_SOURCE_DIR}/src/nn/kernels_avx2.cpp PROPERTIES COMPILE_OPTIONS
    "${SNAKE_RL_AVX2_FLAGS}")
  set_source_files_properties(${PROJECT_SOURCE_DIR}/src/nn/kernels_avx512.cpp PROPERTIES COMPILE_OPTIONS
    "${SNAKE_RL_AVX512_FLAGS}")
endif()

# One library per layer. Sources are globbed per layer folder so a new file in src/<layer>/
# joins its layer without editing this file; CONFIGURE_DEPENDS re-globs on every build.
function(snake_rl_layer name)
  cmake_parse_arguments(ARG "" "" "PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  file(GLOB_RECURSE sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/${name}/*.cpp)
  if(NOT sources)
    message(FATAL_ERROR "layer '${name}' has no sources in src/${name}/")
  endif()
  add_library(snake_rl_${name} ${sources})
  target_include_directories(snake_rl_${name} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>)
  target_compile_options(snake_rl_${name} PRIVATE ${SNAKE_RL_WARNINGS} PUBLIC ${SNAKE_RL_OPT})
  target_link_libraries(snake_rl_${name} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  set_target_properties(snake_rl_${name} PROPERTIES
    LIBRARY_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_LIB_DESTINATION})
endfunction()

# ---- core (ROS-free) ----
find_package(Threads REQUIRED)
snake_rl_layer(common PUBLIC_DEPS Eigen3::Eigen Threads::Threads)
snake_rl_layer(nn PUBLIC_DEPS snake_rl_common)
snake_rl_layer(env PUBLIC_DEPS snake_rl_common PRIVATE_DEPS ${urdfdom_LIBRARIES})
target_include_directories(snake_rl_env PRIVATE ${urdfdom_INCLUDE_DIRS})
target_link_libraries(snake_rl_env PUBLIC snake_rl_mujoco)

snake_rl_layer(sim PUBLIC_DEPS snake_rl_env)  # what the sim node does on top of the env, without ROS
snake_rl_layer(rl PUBLIC_DEPS snake_rl_nn snake_rl_env)
snake_rl_layer(train PUBLIC_DEPS snake_rl_rl yaml-cpp)  # also the learner node's ROS-free PolicyController
# Where config/ and urdf/ are found at run time (overridable by $SNAKE_RL_DIR).
target_compile_definitions(snake_rl_train PRIVATE SNAKE_RL_SHARE_DIR="${PROJECT_SOURCE_DIR}")

set(SNAKE_RL_CORE_LIBS snake_rl_common snake_rl_nn snake_rl_env snake_rl_sim snake_rl_rl snake_rl_train)

# ---- executables (tools) ----
function(snake_rl_tool name source)
  add_executable(${name} ${source})
  target_compile_options(${name} PRIVATE ${SNAKE_RL_WARNINGS})
  target_link_libraries(${name} PRIVATE ${ARGN})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})
  install(TARGETS ${name} RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
endfunction()

if(EXISTS ${PROJECT_SOURCE_DIR}/src/tools/swimmer_demo.cpp)
  snake_rl_tool(swimmer_demo src/tools/swimmer_demo.cpp snake_rl_env)
endif()

if(EXISTS ${PROJECT_SOURCE_DIR}/src/train/agent_factory.cpp)
  snake_rl_tool(train src/tools/train.cpp snake_rl_train)
  snake_rl_tool(evaluate src/tools/evaluate.cpp snake_rl_train)
  snake_rl_tool(rollout src/tools/rollout.cpp snake_rl_train)
  snake_rl_tool(probe_critic src/tools/probe_critic.cpp snake_rl_train)
endif()

# ---- benchmarks (not tests) ----
if(SNAKE_RL_BUILD_BENCHMARKS)
  if(EXISTS ${PROJECT_SOURCE_DIR}/bench/env_throughput.cpp)
    snake_rl_tool(env_throughput bench/env_throughput.cpp snake_rl_env)
  endif()
  if(EXISTS ${PROJECT_SOURCE_DIR}/bench/train_throughput.cpp)
    snake_rl_tool(train_throughput bench/train_throughput.cpp snake_rl_train)
  endif()
  # The libtorch comparison only where Debian's libtorch-dev is installed (scripts/run_benchmarks.sh installs
  # it); the build and the tests never need it. Its TorchConfig.cmake is in /usr/lib/<arch>/cmake/Torch/.
  # Not part of `all` (and not installed): libtorch's headers take minutes to compile, which a build for the
  # tests should not pay because libtorch happens to be on the machine. `--target nn_vs_libtorch` builds it.
  if(EXISTS ${PROJECT_SOURCE_DIR}/bench/nn_vs_libtorch.cpp)
    find_package(Torch CONFIG QUIET)
    if(Torch_FOUND)
      # The FMA-peak blocks of the SIMD paths, compiled with the kernels' flags and picked at run time.
      add_executable(nn_vs_libtorch EXCLUDE_FROM_ALL bench/nn_vs_libtorch.cpp bench/fma_peak_avx2.cpp
        bench/fma_peak_avx512.cpp)
      if(SNAKE_RL_X86_64)
        set_source_files_properties(bench/fma_peak_avx2.cpp PROPERTIES COMPILE_OPTIONS "${SNAKE_RL_AVX2_FLAGS}")
        set_source_files_properties(bench/fma_peak_avx512.cpp PROPERTIES COMPILE_OPTIONS "${SNAKE_RL_AVX512_FLAGS}")
      endif()
      target_compile_options(nn_vs_libtorch PRIVATE ${SNAKE_RL_WARNINGS})
      target_link_libraries(nn_vs_libtorch PRIVATE snake_rl_nn ${TORCH_LIBRARIES} ${CMAKE_DL_LIBS})
      set_target_properties(nn_vs_libtorch PROPERTIES
        RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})
      message(STATUS "snake_rl: nn_vs_libtorch benchmark available (libtorch ${Torch_VERSION}): --target nn_vs_libtorch")
    else()
      message(STATUS "snake_rl: libtorch not found (apt-get install libtorch-dev): no nn_vs_libtorch benchmark")
    endif()
  endif()
endif()

# ---- tests: one gtest executable per layer, fed by test/unit/<layer>/*.cpp ----
include(cmake/testing.cmake)  # snake_rl_add_gtest: catkin_add_gtest with a time limit
if(CATKIN_ENABLE_TESTING)
  # test folder -> the library it tests (which brings its own dependencies)
  set(test_lib_common snake_rl_common)
  set(test_lib_nn snake_rl_nn)
  set(test_lib_env snake_rl_env)
  set(test_lib_swimmer snake_rl_env)
  set(test_lib_sim snake_rl_sim)
  set(test_lib_rl snake_rl_rl)
  set(test_lib_train snake_rl_train)
  set(test_lib_dqn snake_rl_train)
  set(test_lib_ddpg snake_rl_train)
  set(test_lib_ppo snake_rl_train)
  set(test_lib_controller snake_rl_train)
  foreach(layer common nn env swimmer sim rl train dqn ddpg ppo controller)
    file(GLOB test_sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/test/unit/${layer}/*.cpp)
    if(test_sources)
      snake_rl_add_gtest(snake_rl_test_${layer} ${test_sources} WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
      target_compile_options(snake_rl_test_${layer} PRIVATE ${SNAKE_RL_WARNINGS})
      target_compile_definitions(snake_rl_test_${layer} PRIVATE SNAKE_RL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
      target_link_libraries(snake_rl_test_${layer} ${test_lib_${layer}} gtest_main)
    endif()
  endforeach()
  # The fault-injection test kills the train tool: it needs the binary.
  if(TARGET snake_rl_test_train AND TARGET train)
    add_dependencies(snake_rl_test_train train)
    target_compile_definitions(snake_rl_test_train PRIVATE SNAKE_RL_TRAIN_BIN="$<TARGET_FILE:train>")
  endif()
endif()

include(cmake/ros_nodes.cmake)

install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})
install(TARGETS ${SNAKE_RL_CORE_LIBS}
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})
install(DIRECTORY launch urdf config DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
