<?xml version="1.0"?>
<!-- Training: the swimmer sim (sim.launch: swimmer_sim in lockstep, robot_state_publisher, RViz on request) and
     the learner snake_policy, which drives the sim over its topics (env ros; waits for it if it dies and is
     respawned). With autostart the run starts at launch. The learner logs a progress line every 5 s and, at the
     end, the final evaluation, the run dir and the checkpoint, and writes RUN_DIR/RUN_ID/result.yaml; with
     exit_when_done it then exits, which ends the whole launch (the node is then required, and roslaunch says so
     in its REQUIRED banner; scripts/run_main.sh instead ends the launch itself once result.yaml appears).
     roslaunch snake_rl train.launch total_steps:=1000000 exit_when_done:=true
     roslaunch snake_rl train.launch task:=velocity     (track commanded speeds and yaw rates; task:=goal: targets)
     Params, services and topics: docs/ROS_API.md. -->
<launch>
  <arg name="algorithm" default="ppo" doc="ppo | ddpg | dqn | random | wave"/>
  <arg name="task" default="forward" doc="forward | velocity | goal: what the snake learns (env_options.task); the
       sim runs the same task with its default params, as the shipped task configs do"/>
  <arg name="model" default="" doc="URDF of the snake (empty: urdf/swimmer3.urdf), for the sim and the learner's
       evaluation env, e.g. the package's urdf/snake5.urdf; the swimmer configs drive any snake"/>
  <arg name="medium" default="fluid" doc="fluid | ground: the sim's medium; ground picks config/ALGORITHM_swimmer_ground.yaml
       (ppo, wave) and the sim's config/sim_ground.yaml"/>
  <arg name="actuation" default="torque" doc="torque | position: motors or position servos; position picks
       config/ALGORITHM_swimmer[_ground]_servo.yaml (ppo) and the sim's ~actuation"/>
  <arg name="sim_params" default="" doc="YAML file of the sim's params (sim.launch's sim_params), for a config whose
       env_options the sim must share, e.g. config/sim_changing_water.yaml with config/ppo_swimmer_changing_water.yaml;
       empty: sim.launch's default (config/sim_ground.yaml on the ground)"/>
  <arg name="config" default="$(eval find('snake_rl') + '/config/' + algorithm + '_swimmer' + ('_ground' if medium == 'ground' else '') + ('_servo' if actuation == 'position' else '') + '.yaml' if medium == 'ground' or actuation == 'position' else ('' if task == 'forward' else find('snake_rl') + '/config/' + algorithm + '_swimmer_' + task + '.yaml'))"
       doc="YAML config file; empty: config/ALGORITHM_swimmer.yaml (task forward), else config/ALGORITHM_swimmer_TASK.yaml;
       on the ground or with servos config/ALGORITHM_swimmer[_ground][_servo].yaml"/>
  <arg name="heading_observation" default="$(eval 'sincos' if algorithm == 'ddpg' and task == 'forward' else 'raw')"
       doc="the sim's ~heading_observation: it must be the run config's env_options.heading_observation (sincos in
       config/ddpg_swimmer.yaml, raw in every other shipped config)"/>
  <arg name="config_overrides" default="" doc="YAML text applied after the config, e.g. 'agent: {n_steps: 2046}'
       (PPO: agent.n_steps must be a multiple of the number of sims)"/>
  <arg name="total_steps" default="0" doc="training env steps; 0: the config's trainer.total_steps"/>
  <arg name="seed" default="0" doc="run seed"/>
  <arg name="env" default="ros" doc="ros (the learner drives swimmer_sim over its topics, lockstep) | inprocess (the
       swimmer in the learner's process; the sim then only shows the start pose)"/>
  <arg name="autostart" default="true" doc="start training at launch (else call ~start)"/>
  <arg name="exit_when_done" default="false" doc="end the launch once the run is done"/>
  <arg name="run_dir" default="" doc="runs go to RUN_DIR/RUN_ID; empty: $ROS_HOME/snake_rl/runs (~/.ros/snake_rl/runs)"/>
  <arg name="rviz" default="false" doc="start RViz"/>
  <arg name="use_sim_time" default="true" doc="the sim publishes /clock and every node (robot_state_publisher, RViz)
       follows it, so they accept the sim's stamps"/>

  <include file="$(find snake_rl)/launch/sim.launch">
    <arg name="model" value="$(eval model if model else find('snake_rl') + '/urdf/swimmer3.urdf')"/>
    <arg name="rviz" value="$(arg rviz)"/>
    <arg name="use_sim_time" value="$(arg use_sim_time)"/>
    <arg name="task" value="$(arg task)"/>
    <arg name="heading_observation" value="$(arg heading_observation)"/>
    <arg name="medium" value="$(arg medium)"/>
    <arg name="actuation" value="$(arg actuation)"/>
    <arg if="$(eval sim_params != '')" name="sim_params" value="$(arg sim_params)"/>
    <!-- the shipped configs' episode lengths: the goal task's episodes are 2000 steps (80 s), the others 1000 -->
    <arg name="max_episode_steps" value="$(eval 2000 if task == 'goal' else 1000)"/>
  </include>

  <node name="snake_policy" pkg="snake_rl" type="snake_policy" output="screen" required="$(arg exit_when_done)">
    <param name="algorithm" value="$(arg algorithm)"/>
    <param name="config" value="$(arg config)"/>
    <param name="config_overrides" value="$(arg config_overrides)"/>
    <param name="total_steps" value="$(arg total_steps)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="env" value="$(arg env)"/>
    <param if="$(eval model != '')" name="task" value="$(arg model)"/>
    <param name="run_dir" value="$(arg run_dir)"/>
    <param name="autostart" value="$(arg autostart)"/>
    <param name="exit_when_done" value="$(arg exit_when_done)"/>
    <param name="mode" value="train"/>
  </node>
</launch>
