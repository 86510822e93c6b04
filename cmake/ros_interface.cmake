# ROS messages and services of snake_rl (msg/, srv/). Included before catkin_package(), as catkin requires.
