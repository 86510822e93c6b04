# The thesis's DDPG on Pendulum with adaptive parameter-space noise instead of OU (Plappert et al. 2018),
# which the thesis found better. Same table as thesis/ddpg_pendulum.yaml: layers 200, 200; batch 32; lr actor
# 0.0001, critic 0.001; replay 1,000,000; tau 0.001. Keys the thesis does not state keep the values marked
# "assumed"; the parameter-noise ones are baselines' `adaptive-param_0.2` (initial stddev and target
# distance 0.2, adaptation every 50 steps by a factor 1.01, re-perturbed at each episode start).
algorithm: ddpg
env: pendulum
trainer:
  total_steps: 40000        # 200 episodes
  eval_every: 2000
  eval_episodes: 10
env_options: {}
agent:
  actor_hidden: [200, 200]  # thesis
  critic_hidden: [200, 200] # thesis
  activation: relu          # assumed (the paper)
  final_layer_init: 0.003   # assumed (the paper)
  actor_lr: 0.0001          # thesis
  critic_lr: 0.001          # thesis
  gamma: 0.99               # assumed (the paper)
  tau: 0.001                # thesis
  critic_weight_decay: 0.0  # assumed: off
  max_grad_norm: 0.0        # assumed: off
  reward_scale: 1.0         # assumed
  twin_critics: false       # plain DDPG (the thesis)
  policy_delay: 1
  target_noise: 0.0
  target_noise_clip: 0.5
  buffer_size: 1000000      # thesis
  learning_starts: 32       # assumed: one batch
  batch_size: 32            # thesis
  train_frequency: 1        # assumed
  gradient_steps: 1
  random_steps: 0           # assumed: none
  normalize_observations: false  # assumed
  observation_clip: 5.0
  noise: param              # thesis
  ou_theta: 0.15            # unused with param
  ou_sigma: 0.2
  ou_dt: 0.01
  gaussian_sigma: 0.1
  param_noise_initial_stddev: 0.2  # assumed (baselines adaptive-param_0.2)
  param_noise_target: 0.2          # assumed (baselines adaptive-param_0.2)
  param_noise_adoption: 1.01       # assumed (baselines)
  param_noise_adapt_every: 50      # assumed (baselines)
  param_noise_reperturb_every: 0   # assumed: once per episode (baselines)
