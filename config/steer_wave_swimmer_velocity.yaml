# The non-learned baseline of the velocity task: a travelling wave with a speed-scaled amplitude and a steering
# bias (include/snake_rl/rl/steer_wave_agent.h), its five gains found by the cross-entropy method, one episode
# per candidate (about 40 generations of 24). The env options are config/ppo_swimmer_velocity.yaml's.
# train --algorithm steer_wave --env swimmer --config config/steer_wave_swimmer_velocity.yaml
algorithm: steer_wave
env: swimmer
trainer:
  total_steps: 1000000
  eval_every: 0
  eval_episodes: 10
  checkpoint_every: 100000   # checkpoints/step_N.ckpt, the newest 3 kept (trainer.keep_checkpoints)
env_options:
  task: velocity
  cmd_speed_min: 0.0
  cmd_speed_max: 0.2
  cmd_yaw_rate_min: -0.15
  cmd_yaw_rate_max: 0.15
  cmd_zero_probability: 0.1
  cmd_resample_min: 5.0
  cmd_resample_max: 15.0
agent:
  control_period: 0.04
  population: 24
  elites: 6
