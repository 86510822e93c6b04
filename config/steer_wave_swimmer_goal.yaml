# The non-learned baseline of the goal task: a travelling wave with a speed-scaled amplitude and a steering
# bias (include/snake_rl/rl/steer_wave_agent.h), its five gains found by the cross-entropy method, one episode
# per candidate (about 40 generations of 24). The env options are config/ppo_swimmer_goal.yaml's.
# train --algorithm steer_wave --env swimmer --config config/steer_wave_swimmer_goal.yaml
algorithm: steer_wave
env: swimmer
trainer:
  total_steps: 1000000
  eval_every: 0
  eval_episodes: 10
  checkpoint_every: 100000   # checkpoints/step_N.ckpt, the newest 3 kept (trainer.keep_checkpoints)
env_options:
  max_episode_steps: 2000
  task: goal
  goal_radius: 0.5
  goal_distance_min: 1.5
  goal_distance_max: 6.0
  goal_observe_distance_max: 6.0  # as config/ppo_swimmer_goal.yaml (the wave steers by the bearing alone
  goal_phase_hz: 0.7              # and keeps its own clock: both only so a sim serves either config)
agent:
  control_period: 0.04
  population: 24
  elites: 6
