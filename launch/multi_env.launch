<?xml version="1.0"?>
<!-- One learner on several simulators: NUM_ENVS lockstep swimmer_sim nodes (respawned if they die) in namespaces
     swimmer_0 .. swimmer_{NUM_ENVS-1}, and snake_policy with ~env ros stepping them all (trainer.num_envs =
     NUM_ENVS; every command goes out before any reply is awaited). Any number of sims (sims.launch counts by
     including itself). Evaluation runs on the learner's in-process copy of the model.
     roslaunch snake_rl multi_env.launch num_envs:=4 total_steps:=300000 exit_when_done:=true
     Sims on other machines:
       - LOCAL_SIMS < NUM_ENVS starts only swimmer_0 .. swimmer_{LOCAL_SIMS-1} here; start the rest on the other
         machine with sims.launch first:=LOCAL_SIMS (its ROS_MASTER_URI naming this master), or
       - REMOTE_HOST starts them there from here, over ssh (a roslaunch <machine>; REMOTE_ENV_LOADER must exist on
         that host and set up its ROS environment).
     Params, services and topics: docs/ROS_API.md, "Outgrowing one machine". -->
<launch>
  <arg name="num_envs" default="2" doc="number of sims the learner steps (>= 1)"/>
  <arg name="local_sims" default="$(arg num_envs)" doc="how many of them start on this machine (the first ones)"/>
  <arg name="remote_host" default="" doc="start sims LOCAL_SIMS .. NUM_ENVS-1 on this host over ssh (roslaunch machine)"/>
  <arg name="remote_user" default="" doc="ssh user on REMOTE_HOST (empty: ssh's default)"/>
  <arg name="remote_env_loader" default="$(find snake_rl)/scripts/env_loader.sh"
       doc="script on REMOTE_HOST that sets up its ROS environment and execs its arguments (roslaunch env-loader);
            the default assumes the same checkout path and build/ there"/>
  <arg name="algorithm" default="ppo" doc="ppo | ddpg | dqn | random"/>
  <arg name="config" default="" doc="YAML config file; empty: config/ALGORITHM_swimmer.yaml"/>
  <arg name="heading_observation" default="$(eval 'sincos' if algorithm == 'ddpg' else 'raw')"
       doc="the sims' ~heading_observation: the run config's env_options.heading_observation (sincos in
       config/ddpg_swimmer.yaml, raw in the other shipped configs)"/>
  <arg name="config_overrides" default="" doc="YAML text applied after the config, e.g. 'agent: {n_steps: 2046}'
       (PPO: agent.n_steps must be a multiple of the number of sims)"/>
  <arg name="total_steps" default="0" doc="training env steps over all sims; 0: the config's trainer.total_steps"/>
  <arg name="seed" default="0" doc="run seed"/>
  <arg name="model" default="$(find snake_rl)/urdf/swimmer3.urdf" doc="URDF of the snake every sim runs"/>
  <arg name="task" default="swimmer" doc="the learner's env: swimmer, or the same URDF path as model"/>
  <arg name="autostart" default="true" doc="start training at launch (else call ~start)"/>
  <arg name="exit_when_done" default="false" doc="end the launch once the run is done"/>
  <arg name="run_dir" default="" doc="runs go to RUN_DIR/RUN_ID; empty: $ROS_HOME/snake_rl/runs"/>
  <arg name="use_sim_time" default="true" doc="swimmer_0 publishes /clock and every node follows it"/>

  <param if="$(arg use_sim_time)" name="/use_sim_time" value="true"/>

  <include if="$(eval local_sims > 0)" file="$(find snake_rl)/launch/sims.launch">
    <arg name="count" value="$(arg local_sims)"/>
    <arg name="model" value="$(arg model)"/>
    <arg name="clock_index" value="$(eval 0 if use_sim_time else -1)"/>
    <arg name="heading_observation" value="$(arg heading_observation)"/>
  </include>

  <node name="snake_policy" pkg="snake_rl" type="snake_policy" output="screen" required="$(arg exit_when_done)">
    <param name="algorithm" value="$(arg algorithm)"/>
    <param name="config" value="$(arg config)"/>
    <param name="config_overrides" value="$(arg config_overrides)"/>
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

  <!-- Last: a default machine applies to every node after it in the file, groups notwithstanding. -->
  <group if="$(eval remote_host != '' and num_envs > local_sims)">
    <machine name="sims_host" address="$(arg remote_host)" user="$(arg remote_user)"
             env-loader="$(arg remote_env_loader)" default="true"/>
    <include file="$(find snake_rl)/launch/sims.launch">
      <arg name="first" value="$(arg local_sims)"/>
      <arg name="count" value="$(eval num_envs - local_sims)"/>
      <arg name="model" value="$(arg model)"/>
      <arg name="clock_index" value="$(eval 0 if use_sim_time else -1)"/>
      <arg name="heading_observation" value="$(arg heading_observation)"/>
    </include>
  </group>
</launch>
