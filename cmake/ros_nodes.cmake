# The ROS layer (snake_rl_ros), the nodes and the rostest suites. Included after catkin_package().
find_package(roslib REQUIRED)  # ros::package::getPath, for the default ~model
find_package(rosgraph_msgs REQUIRED)  # /clock

# ---- snake_rl_ros: conversions, SwimmerSim (over sim::SwimmerSimCore) and RosSwimmerEnv ----
file(GLOB snake_rl_ros_sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/ros/*.cpp)
# The policy and deploy nodes' sources need the trainer; they form snake_rl_policy (below) so the sim stays light.
list(FILTER snake_rl_ros_sources EXCLUDE REGEX "/(policy|deploy)_[a-z_]*\\.cpp$")
add_library(snake_rl_ros ${snake_rl_ros_sources})
target_include_directories(snake_rl_ros PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  ${CATKIN_DEVEL_PREFIX}/${CATKIN_GLOBAL_INCLUDE_DESTINATION})
target_include_directories(snake_rl_ros SYSTEM PUBLIC ${catkin_INCLUDE_DIRS} ${roslib_INCLUDE_DIRS}
  ${rosgraph_msgs_INCLUDE_DIRS})
target_compile_options(snake_rl_ros PRIVATE ${SNAKE_RL_WARNINGS})
target_link_libraries(snake_rl_ros PUBLIC snake_rl_sim ${catkin_LIBRARIES} ${roslib_LIBRARIES})
add_dependencies(snake_rl_ros ${PROJECT_NAME}_generate_messages_cpp)
set_target_properties(snake_rl_ros PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_LIB_DESTINATION})
install(TARGETS snake_rl_ros
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})

# ---- nodes ----
# snake_rl_node(NAME SOURCE LIBRARY): a node executable in the package's bin dir (rosrun finds it), installed.
function(snake_rl_node name source library)
  add_executable(${name} ${source})
  target_compile_options(${name} PRIVATE ${SNAKE_RL_WARNINGS})
  target_link_libraries(${name} PRIVATE ${library})
  set_target_properties(${name} PROPERTIES
    RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})
  install(TARGETS ${name} RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
endfunction()

snake_rl_node(swimmer_sim src/nodes/swimmer_sim_node.cpp snake_rl_ros)
install(DIRECTORY msg srv DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

# ---- tests ----
if(CATKIN_ENABLE_TESTING)
  # No master: the message conversions.
  snake_rl_add_gtest(snake_rl_test_ros_core test/ros/conversions_test.cpp
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  if(TARGET snake_rl_test_ros_core)
    target_compile_options(snake_rl_test_ros_core PRIVATE ${SNAKE_RL_WARNINGS})
    target_compile_definitions(snake_rl_test_ros_core PRIVATE SNAKE_RL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    target_link_libraries(snake_rl_test_ros_core snake_rl_ros gtest_main)
  endif()

  # With a master: each .test starts swimmer_sim and a gtest node that talks to it.
  find_package(rostest REQUIRED)
  add_rostest_gtest(snake_rl_test_sim_lockstep test/ros/sim_lockstep.test test/ros/sim_lockstep_test.cpp)
  add_rostest_gtest(snake_rl_test_sim_realtime test/ros/sim_realtime.test test/ros/sim_realtime_test.cpp)
  foreach(t snake_rl_test_sim_lockstep snake_rl_test_sim_realtime)
    target_compile_options(${t} PRIVATE ${SNAKE_RL_WARNINGS})
    target_compile_definitions(${t} PRIVATE SNAKE_RL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
      SWIMMER_SIM_BIN="$<TARGET_FILE:swimmer_sim>")
    target_link_libraries(${t} snake_rl_ros ${GTEST_LIBRARIES})
    add_dependencies(${t} swimmer_sim)
  endforeach()
endif()

# ---- snake_rl_policy: PolicyNode (over train::PolicyController) and DeployNode (over train::Policy); the nodes
# snake_policy and snake_deploy ----
add_library(snake_rl_policy ${PROJECT_SOURCE_DIR}/src/ros/policy_node.cpp ${PROJECT_SOURCE_DIR}/src/ros/deploy_node.cpp)
target_compile_options(snake_rl_policy PRIVATE ${SNAKE_RL_WARNINGS})
target_link_libraries(snake_rl_policy PUBLIC snake_rl_ros snake_rl_train)
set_target_properties(snake_rl_policy PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_LIB_DESTINATION})
install(TARGETS snake_rl_policy
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})

snake_rl_node(snake_policy src/nodes/policy_node.cpp snake_rl_policy)
snake_rl_node(snake_deploy src/nodes/deploy_node.cpp snake_rl_policy)

if(CATKIN_ENABLE_TESTING)
  # With a master: snake_policy's services through ROS, and both nodes' bad params.
  add_rostest_gtest(snake_rl_test_policy_services test/ros/policy_services.test test/ros/policy_services_test.cpp)
  target_compile_options(snake_rl_test_policy_services PRIVATE ${SNAKE_RL_WARNINGS})
  target_link_libraries(snake_rl_test_policy_services snake_rl_ros ${GTEST_LIBRARIES})
  add_dependencies(snake_rl_test_policy_services snake_policy snake_deploy)
  target_compile_definitions(snake_rl_test_policy_services PRIVATE SNAKE_POLICY_BIN="$<TARGET_FILE:snake_policy>"
    SNAKE_DEPLOY_BIN="$<TARGET_FILE:snake_deploy>")
endif()

# ---- the ROS env (RosSwimmerEnv, in snake_rl_ros) against running sims ----
if(CATKIN_ENABLE_TESTING)
  # ros_env: three lockstep sims; the env against the in-process swimmer (hence snake_rl_train's makeEnv).
  # sim_respawn: a sim with respawn="true" killed mid-episode.
  add_rostest_gtest(snake_rl_test_ros_env test/ros/ros_env.test test/ros/ros_env_test.cpp)
  add_rostest_gtest(snake_rl_test_sim_respawn test/ros/sim_respawn.test test/ros/sim_respawn_test.cpp)
  foreach(t snake_rl_test_ros_env snake_rl_test_sim_respawn)
    target_compile_options(${t} PRIVATE ${SNAKE_RL_WARNINGS})
    target_compile_definitions(${t} PRIVATE SNAKE_RL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    target_link_libraries(${t} snake_rl_ros snake_rl_train ${GTEST_LIBRARIES})
    add_dependencies(${t} swimmer_sim)
  endforeach()
endif()

# ---- deploy: snake_deploy driving a realtime sim ----
if(CATKIN_ENABLE_TESTING)
  # The gtest trains its own checkpoint with the train tool, then starts snake_deploy on it (both by path).
  add_rostest_gtest(snake_rl_test_deploy test/ros/deploy.test test/ros/deploy_test.cpp)
  target_compile_options(snake_rl_test_deploy PRIVATE ${SNAKE_RL_WARNINGS})
  target_compile_definitions(snake_rl_test_deploy PRIVATE TRAIN_BIN="$<TARGET_FILE:train>"
    SNAKE_DEPLOY_BIN="$<TARGET_FILE:snake_deploy>")
  target_link_libraries(snake_rl_test_deploy snake_rl_ros ${GTEST_LIBRARIES})
  add_dependencies(snake_rl_test_deploy swimmer_sim snake_deploy train)

  # The same for the command tasks: cmd_vel steers a velocity policy, a goal draws a goal policy.
  add_rostest_gtest(snake_rl_test_deploy_commands test/ros/deploy_commands.test test/ros/deploy_commands_test.cpp)
  target_compile_options(snake_rl_test_deploy_commands PRIVATE ${SNAKE_RL_WARNINGS})
  target_compile_definitions(snake_rl_test_deploy_commands PRIVATE TRAIN_BIN="$<TARGET_FILE:train>"
    SNAKE_DEPLOY_BIN="$<TARGET_FILE:snake_deploy>" SNAKE_RL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_libraries(snake_rl_test_deploy_commands snake_rl_ros ${GTEST_LIBRARIES})
  add_dependencies(snake_rl_test_deploy_commands swimmer_sim snake_deploy train)
endif()

# ---- training through ROS: snake_policy with ~env ros on two sims, one of them killed mid-run ----
if(CATKIN_ENABLE_TESTING)
  # The gtest also trains the same run in-process (snake_rl_train) to compare the episodes.
  add_rostest_gtest(snake_rl_test_ros_training test/ros/ros_training.test test/ros/ros_training_test.cpp)
  target_compile_options(snake_rl_test_ros_training PRIVATE ${SNAKE_RL_WARNINGS})
  target_link_libraries(snake_rl_test_ros_training snake_rl_ros snake_rl_train ${GTEST_LIBRARIES})
  add_dependencies(snake_rl_test_ros_training swimmer_sim snake_policy)
  # The same gtest with the sims on other loopback addresses (127.0.0.2, 127.0.0.3): other hosts to ROS.
  add_rostest(test/ros/ros_training_hosts.test DEPENDENCIES snake_rl_test_ros_training)
endif()

# ---- the nodes through ROS's stock command-line tools (rostopic, rosservice, rosbag), as docs/ROS_API.md prints ----
if(CATKIN_ENABLE_TESTING)
  # A Python unittest, test/ros/stock_tools_test.py (executable; rostest finds it in the package's source tree), on a
  # lockstep sim, a realtime sim and snake_policy with ~env ros. A tool that cannot load a message or service type
  # fails it, naming the tool, the type and the missing Python package.
  add_rostest(test/ros/stock_tools.test DEPENDENCIES swimmer_sim snake_policy snake_deploy train)
endif()

# ---- benchmark: ros_lockstep (bench/ros_lockstep.cpp) ----
# Here, not in the benchmark block of CMakeLists.txt: it needs snake_rl_ros, which exists only from this file on.
# It spawns swimmer_sim from its own directory (and rosmaster from PATH), so it depends on swimmer_sim.
if(SNAKE_RL_BUILD_BENCHMARKS AND EXISTS ${PROJECT_SOURCE_DIR}/bench/ros_lockstep.cpp)
  snake_rl_tool(ros_lockstep bench/ros_lockstep.cpp snake_rl_ros snake_rl_train)
  add_dependencies(ros_lockstep swimmer_sim)
endif()
