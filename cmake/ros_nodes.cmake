# The ROS layer (snake_rl_ros), the nodes and the rostest suites. Included after catkin_package().
