<?xml version="1.0"?>
<package format="3">
  <name>snake_rl</name>
  <version>0.1.0</version>
  <description>
    Deep reinforcement learning for a simulated snake robot (MuJoCo swimmer): DQN, DDPG and PPO
    with the exploration extensions of the thesis "Reinforcement Learning for Adaptive Locomotion of
    a Snake-like Robot", a ROS-free C++ core and ROS 1 nodes for simulation, training and deployment.
  </description>
  <maintainer email="snake_rl@example.com">snake_rl developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>

  <depend>roscpp</depend>
  <depend>std_msgs</depend>
  <depend>std_srvs</depend>
  <depend>sensor_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>tf2_ros</depend>
  <depend>visualization_msgs</depend>
  <depend>roslib</depend>
  <depend>rosgraph_msgs</depend>
  <depend>eigen</depend>
  <depend>urdfdom</depend>
  <depend>yaml-cpp</depend>
  <depend>mujoco</depend>

  <build_depend>message_generation</build_depend>
  <exec_depend>message_runtime</exec_depend>
  <exec_depend>robot_state_publisher</exec_depend>

  <test_depend>rostest</test_depend>
  <test_depend>gtest</test_depend>
</package>
