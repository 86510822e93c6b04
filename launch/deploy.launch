<?xml version="1.0"?>
<!-- Deployment: the swimmer sim in realtime mode and snake_deploy, which loads a checkpoint and
     drives the sim from joint_states + odom to joint_commands (the learned gait, in real time; RViz shows it).
     A velocity policy follows /cmd_vel (geometry_msgs/Twist), a goal policy /goal and RViz's 2D Nav Goal.
     The sim runs one endless episode, so the snake goes where it is sent instead of jumping back to the start.
     roslaunch snake_rl deploy.launch checkpoint:=$HOME/.ros/snake_rl/runs/RUN_ID/checkpoints/final.ckpt rviz:=true
     Params, services and topics: docs/ROS_API.md. -->
<launch>
  <arg name="checkpoint" doc="checkpoint file (a continuous-action run: ppo, ddpg, random, wave)"/>
  <arg name="rviz" default="false" doc="start RViz"/>
  <arg name="ns" default="swimmer" doc="robot namespace of the sim"/>
  <arg name="cmd_timeout" default="0.5" doc="velocity policy: s without cmd_vel before the snake stops"/>
  <arg name="max_episode_steps" default="0" doc="the sim's episode limit; 0: one endless episode"/>
  <arg name="model" default="$(find snake_rl)/urdf/swimmer3.urdf" doc="URDF of the snake the checkpoint was trained on"/>
  <arg name="medium" default="fluid" doc="fluid | ground: as the checkpoint was trained (env_options.medium)"/>
  <arg name="actuation" default="torque" doc="torque | position: as the checkpoint was trained (env_options.actuation);
       servos get joint position targets in rad on joint_commands, motors normalized efforts"/>

  <include file="$(find snake_rl)/launch/sim.launch">
    <arg name="mode" value="realtime"/>
    <arg name="rviz" value="$(arg rviz)"/>
    <arg name="ns" value="$(arg ns)"/>
    <arg name="use_sim_time" value="true"/>
    <arg name="max_episode_steps" value="$(arg max_episode_steps)"/>
    <arg name="model" value="$(arg model)"/>
    <arg name="medium" value="$(arg medium)"/>
    <arg name="actuation" value="$(arg actuation)"/>
  </include>

  <node name="snake_deploy" pkg="snake_rl" type="snake_deploy" output="screen" required="true">
    <param name="checkpoint" value="$(arg checkpoint)"/>
    <param name="sim_ns" value="$(arg ns)"/>
    <param name="cmd_timeout" value="$(arg cmd_timeout)"/>
  </node>
</launch>
