<?xml version="1.0"?>
<!-- The swimmer simulator in its namespace: swimmer_sim, robot_state_publisher from the same URDF, and RViz
     on request. Topics, services and params: docs/ROS_API.md.
     roslaunch snake_rl sim.launch mode:=realtime rviz:=true -->
<launch>
  <arg name="mode" default="lockstep" doc="lockstep (each step_command or joint_commands message advances one control period) | realtime"/>
  <arg name="model" default="$(find snake_rl)/urdf/swimmer3.urdf" doc="URDF of the snake"/>
  <arg name="rviz" default="false" doc="start RViz with rviz/swimmer.rviz"/>
  <arg name="ns" default="swimmer" doc="robot namespace of the topics"/>
  <arg name="max_episode_steps" default="1000" doc="the sim's ~max_episode_steps: the episode's time limit (0: none)"/>
  <arg name="task" default="forward" doc="forward | velocity | goal: the observation and reward the sim computes (~task)"/>
  <arg name="heading_observation" default="raw" doc="forward task: the yaw as gym's unwrapped angle (raw) or as cos, sin
       (sincos) (~heading_observation)"/>
  <arg name="medium" default="fluid" doc="fluid | ground: swim, or crawl on a plane with anisotropic friction (the
       physics of config/sim_ground.yaml, which matches config/*_swimmer_ground.yaml)"/>
  <arg name="sim_params" default="$(eval find('snake_rl') + '/config/sim_ground.yaml' if medium == 'ground' else (find('snake_rl') + '/config/sim_goal.yaml' if task == 'goal' else ''))"
       doc="YAML file of the sim's private params, loaded last (e.g. config/sim_changing_water.yaml: domain
       randomization as in config/ppo_swimmer_changing_water.yaml); default: config/sim_ground.yaml on the ground,
       config/sim_goal.yaml for the goal task (the shipped goal configs' target ranges, distance cap and clock)"/>
  <arg name="actuation" default="torque" doc="torque | position: motors taking normalized efforts, or position servos
       taking joint position targets in rad on joint_commands (~actuation)"/>
  <arg name="use_sim_time" default="false"
       doc="true: set /use_sim_time so every node (RViz, robot_state_publisher) follows the sim's /clock"/>

  <!-- Only ever set, never cleared: a parent launch file may have set it already. -->
  <param if="$(arg use_sim_time)" name="/use_sim_time" value="true"/>

  <group ns="$(arg ns)">
    <param name="robot_description" textfile="$(arg model)"/>

    <!-- respawn: a learner waits (waiting_for_sim) and resumes when the sim is back. -->
    <node name="swimmer_sim" pkg="snake_rl" type="swimmer_sim" respawn="true" respawn_delay="1" output="screen">
      <param name="model" value="$(arg model)"/>
      <param name="mode" value="$(arg mode)"/>
      <param name="task" value="$(arg task)"/>
      <param name="heading_observation" value="$(arg heading_observation)"/>
      <param name="max_episode_steps" value="$(arg max_episode_steps)"/>
      <param name="actuation" value="$(arg actuation)"/>
      <rosparam if="$(eval sim_params != '')" command="load" file="$(arg sim_params)"/>
    </node>

    <!-- The link frames below the head, from joint_states; the head itself comes from swimmer_sim's tf. -->
    <node name="robot_state_publisher" pkg="robot_state_publisher" type="robot_state_publisher"/>

    <node if="$(arg rviz)" name="rviz" pkg="rviz" type="rviz" args="-d $(find snake_rl)/rviz/swimmer.rviz"/>
  </group>
</launch>
