<?xml version="1.0"?>
<!-- COUNT lockstep swimmer sims in namespaces NS_PREFIX_FIRST .. NS_PREFIX_{FIRST+COUNT-1}, and nothing else: the
     launch for a machine that lends its cores to a learner elsewhere. It counts by including itself (no limit
     of its own). On a second machine, with the learner's master:
       export ROS_MASTER_URI=http://LEARNER_HOST:11311 ROS_IP=THIS_HOST_IP
       roslaunch snake_rl sims.launch first:=4 count:=4        # swimmer_4 .. swimmer_7
     and on the learner: roslaunch snake_rl multi_env.launch num_envs:=8 local_sims:=4
     docs/ROS_API.md, "Outgrowing one machine". -->
<launch>
  <arg name="count" doc="number of sims to start here (>= 1)"/>
  <arg name="first" default="0" doc="index of the first sim: its namespace is NS_PREFIX_FIRST"/>
  <arg name="ns_prefix" default="swimmer" doc="namespaces NS_PREFIX_i, as the learner's ~sim_ns expects"/>
  <arg name="model" default="$(find snake_rl)/urdf/swimmer3.urdf" doc="URDF of the snake every sim runs"/>
  <arg name="clock_index" default="-1" doc="index of the one sim that publishes /clock (-1: none of these)"/>
  <arg name="respawn" default="true" doc="restart a sim that dies (the learner waits for it)"/>
  <arg name="heading_observation" default="raw" doc="the sims' ~heading_observation: the run config's
       env_options.heading_observation (raw | sincos)"/>

  <include file="$(find snake_rl)/launch/swimmer_instance.launch">
    <arg name="ns" value="$(arg ns_prefix)_$(arg first)"/>
    <arg name="model" value="$(arg model)"/>
    <arg name="frame_prefix" value="$(arg ns_prefix)_$(arg first)"/>
    <arg name="publish_clock" value="$(eval first == clock_index)"/>
    <arg name="respawn" value="$(arg respawn)"/>
    <arg name="heading_observation" value="$(arg heading_observation)"/>
  </include>
  <include if="$(eval count > 1)" file="$(find snake_rl)/launch/sims.launch">
    <arg name="count" value="$(eval count - 1)"/>
    <arg name="first" value="$(eval first + 1)"/>
    <arg name="ns_prefix" value="$(arg ns_prefix)"/>
    <arg name="model" value="$(arg model)"/>
    <arg name="clock_index" value="$(arg clock_index)"/>
    <arg name="respawn" value="$(arg respawn)"/>
    <arg name="heading_observation" value="$(arg heading_observation)"/>
  </include>
</launch>
