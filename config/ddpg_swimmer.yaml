# DDPG on the 3-link swimmer: our tuned defaults (the CLI's default for `--algorithm ddpg --env swimmer`).
# Keys of `agent` are DdpgConfig's (include/snake_rl/rl/ddpg_agent.h), one for one.
# TD3's three fixes are on (twin critics, actor and targets every second critic step, target smoothing noise
# 0.2 clipped at 0.5): without them two of three seeds lost the gait they had found (measured with gym's raw
# yaw, before the heading option below existed).
# The swimmer observes its yaw as cos, sin (env_options.heading_observation): with gym's unwrapped angle the
# critic rates yaw values beyond those it was trained on higher and higher, and on some seeds the actor
# learns to turn towards them and swims in circles (docs/RESULTS.md, "DDPG: the turning collapse").
# gamma 0.999 with tau 0.001 is the only pair of the plain-DDPG search that found the gait on both of
# seeds 1 and 2.
algorithm: ddpg
env: swimmer
trainer:
  total_steps: 1000000
  eval_every: 50000
  eval_episodes: 5
  threads: 0                # 0: the twin critics step on two threads (same numbers on one)
  checkpoint_every: 250000   # checkpoints/step_N.ckpt (with the 1M replay buffer: about 160 MB each), the newest 3 kept
env_options:
  heading_observation: sincos  # cos, sin of the yaw instead of gym's unwrapped angle
agent:
  actor_hidden: [128, 128]
  critic_hidden: [128, 128]
  activation: relu
  final_layer_init: 0.003
  actor_lr: 0.0001
  critic_lr: 0.001
  gamma: 0.999              # the reward is a velocity: only a long horizon sees a gait pay off
  tau: 0.001                # slow targets keep the long-horizon Q from chasing itself
  critic_weight_decay: 0.0
  max_grad_norm: 0.0
  reward_scale: 1.0
  twin_critics: true        # TD3: the target takes the smaller of two critics (overestimation)
  policy_delay: 2           # TD3: the actor and the targets move every second critic step
  target_noise: 0.2         # TD3: the target action is smoothed (clipped Gaussian, [-1, 1] units)
  target_noise_clip: 0.5
  buffer_size: 1000000
  learning_starts: 10000
  batch_size: 128
  train_frequency: 1
  gradient_steps: 1
  random_steps: 10000
  normalize_observations: false
  observation_clip: 5.0
  noise: gaussian
  ou_theta: 0.15
  ou_sigma: 0.2
  ou_dt: 0.01
  gaussian_sigma: 0.1
  param_noise_initial_stddev: 0.1
  param_noise_target: 0.2
  param_noise_adoption: 1.01
  param_noise_adapt_every: 50
  param_noise_reperturb_every: 0
