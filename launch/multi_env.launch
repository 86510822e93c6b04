<?xml version="1.0"?>
<!-- One learner on several simulators: NUM_ENVS swimmer_sim nodes (lockstep, respawned if they die) in
     namespaces swimmer_0 .. swimmer_{NUM_ENVS-1}, and snake_policy with ~env ros stepping them together, one
     per thread (trainer.num_envs = NUM_ENVS). Up to 8 sims (roslaunch has no loops). Evaluation runs on the
     learner's in-process copy of the model.
     roslaunch snake_rl multi_env.launch num_envs:=2 total_steps:=300000 exit_when_done:=true
     Params, services and topics: docs/ROS_API.md. -->
<launch>
  <arg name="num_envs" default="2" doc="number of sims, 1 to 8"/>
  <arg name="algorithm" default="ppo" doc="ppo | ddpg | dqn | random"/>
  <arg name="config" default="" doc="YAML config file; empty: config/ALGORITHM_swimmer.yaml"/>
  <arg name="total_steps" default="0" doc="training env steps over all sims; 0: the config's trainer.total_steps"/>
  <arg name="seed" default="0" doc="run seed"/>
  <arg name="model" default="$(find snake_rl)/urdf/swimmer3.urdf" doc="URDF of the snake every sim runs"/>
  <arg name="task" default="swimmer" doc="the learner's env: swimmer, or the same URDF path as model"/>
  <arg name="autostart" default="true" doc="start training at launch (else call ~start)"/>
  <arg name="exit_when_done" default="false" doc="end the launch once the run is done"/>
  <arg name="run_dir" default="" doc="runs go to RUN_DIR/RUN_ID; empty: $ROS_HOME/snake_rl/runs"/>

  <include file="$(find snake_rl)/launch/swimmer_instance.launch">
    <arg name="ns" value="swimmer_0"/> <arg name="model" value="$(arg model)"/> <arg name="frame_prefix" value="swimmer_0"/>
  </include>
  <include if="$(eval num_envs > 1)" file="$(find snake_rl)/launch/swimmer_instance.launch">
    <arg name="ns" value="swimmer_1"/> <arg name="model" value="$(arg model)"/> <arg name="frame_prefix" value="swimmer_1"/>
  </include>
  <include if="$(eval num_envs > 2)" file="$(find snake_rl)/launch/swimmer_instance.launch">
    <arg name="ns" value="swimmer_2"/> <arg name="model" value="$(arg model)"/> <arg name="frame_prefix" value="swimmer_2"/>
  </include>
  <include if="$(eval num_envs > 3)" file="$(find snake_rl)/launch/swimmer_instance.launch">
    <arg name="ns" value="swimmer_3"/> <arg name="model" value="$(arg model)"/> <arg name="frame_prefix" value="swimmer_3"/>
  </include>
  <include if="$(eval num_envs > 4)" file="$(find snake_rl)/launch/swimmer_instance.launch">
    <arg name="ns" value="swimmer_4"/> <arg name="model" value="$(arg model)"/> <arg name="frame_prefix" value="swimmer_4"/>
  </include>
  <include if="$(eval num_envs > 5)" file="$(find snake_rl)/launch/swimmer_instance.launch">
    <arg name="ns" value="swimmer_5"/> <arg name="model" value="$(arg model)"/> <arg name="frame_prefix" value="swimmer_5"/>
  </include>
  <include if="$(eval num_envs > 6)" file="$(find snake_rl)/launch/swimmer_instance.launch">
    <arg name="ns" value="swimmer_6"/> <arg name="model" value="$(arg model)"/> <arg name="frame_prefix" value="swimmer_6"/>
  </include>
  <include if="$(eval num_envs > 7)" file="$(find snake_rl)/launch/swimmer_instance.launch">
    <arg name="ns" value="swimmer_7"/> <arg name="model" value="$(arg model)"/> <arg name="frame_prefix" value="swimmer_7"/>
  </include>

  <node name="snake_policy" pkg="snake_rl" type="snake_policy" output="screen" required="$(arg exit_when_done)">
    <param name="algorithm" value="$(arg algorithm)"/>
    <param name="config" value="$(arg config)"/>
    <param name="total_steps" value="$(arg total_steps)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="env" value="ros"/>
    <param name="num_envs" value="$(arg num_envs)"/>
    <param name="sim_ns" value="$(eval 'swimmer_0' if num_envs == 1 else 'swimmer')"/>
    <param name="task" value="$(arg task)"/>
    <param name="run_dir" value="$(arg run_dir)"/>
    <param name="autostart" value="$(arg autostart)"/>
    <param name="exit_when_done" value="$(arg exit_when_done)"/>
    <param name="mode" value="train"/>
  </node>
</launch>
