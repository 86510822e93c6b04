<?xml version="1.0"?>
<!-- One simulated swimmer in namespace NS: swimmer_sim and robot_state_publisher from the same URDF. Included
     by sim.launch (one swimmer) and multi_env.launch (several, each with its own tf prefix). -->
<launch>
  <arg name="ns" doc="robot namespace of the topics"/>
  <arg name="model" doc="URDF of the snake"/>
  <arg name="mode" default="lockstep" doc="lockstep | realtime"/>
  <arg name="frame_prefix" default="" doc="tf prefix of the links (several sims in one tf tree), e.g. swimmer_0"/>
  <arg name="publish_clock" default="false" doc="publish /clock (only one sim may)"/>
  <arg name="respawn" default="true" doc="restart the sim if it dies"/>
  <arg name="heading_observation" default="raw" doc="the sim's ~heading_observation: raw | sincos"/>

  <group ns="$(arg ns)">
    <param name="robot_description" textfile="$(arg model)"/>

    <!-- respawn: a learner waits (waiting_for_sim) and resumes when the sim is back. -->
    <node name="swimmer_sim" pkg="snake_rl" type="swimmer_sim" respawn="$(arg respawn)" respawn_delay="1" output="screen">
      <param name="model" value="$(arg model)"/>
      <param name="mode" value="$(arg mode)"/>
      <param name="heading_observation" value="$(arg heading_observation)"/>
      <param name="publish_clock" value="$(arg publish_clock)"/>
      <param name="frame_prefix" value="$(arg frame_prefix)/" if="$(eval frame_prefix != '')"/>
    </node>

    <!-- The link frames below the head, from joint_states; the head itself comes from swimmer_sim's tf. -->
    <node name="robot_state_publisher" pkg="robot_state_publisher" type="robot_state_publisher">
      <param name="tf_prefix" value="$(arg frame_prefix)" if="$(eval frame_prefix != '')"/>
    </node>
  </group>
</launch>
