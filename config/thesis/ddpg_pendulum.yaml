# The thesis's DDPG on Pendulum (the thesis's hyperparameter table): actor and critic layers 200, 200; batch 32; lr actor
# 0.0001, critic 0.001; replay 1,000,000; tau 0.001; OU noise theta 0.15, sigma 0.2. The thesis reports that
# DDPG learned Pendulum within 200 episodes (parameter noise better: thesis/ddpg_param_noise_pendulum.yaml).
# Keys the thesis does not state keep the values marked "assumed" (the DDPG paper's and baselines' choices:
# gamma 0.99, final layers in +-3e-3, OU dt 0.01, learning as soon as one batch is stored, no random phase).
algorithm: ddpg
env: pendulum
trainer:
  total_steps: 40000        # 200 episodes
  eval_every: 2000
  eval_episodes: 10
env_options: {}
agent:
  actor_hidden: [200, 200]  # thesis
  critic_hidden: [200, 200] # thesis (the action enters at the second layer, as in the paper)
  activation: relu          # assumed (the paper)
  final_layer_init: 0.003   # assumed (the paper)
  actor_lr: 0.0001          # thesis
  critic_lr: 0.001          # thesis
  gamma: 0.99               # assumed (the paper)
  tau: 0.001                # thesis
  critic_weight_decay: 0.0  # assumed: off (the paper used 0.01)
  max_grad_norm: 0.0        # assumed: off
  reward_scale: 1.0         # assumed
  twin_critics: false       # plain DDPG (the thesis)
  policy_delay: 1
  target_noise: 0.0
  target_noise_clip: 0.5
  buffer_size: 1000000      # thesis
  learning_starts: 32       # assumed: one batch
  batch_size: 32            # thesis
  train_frequency: 1        # assumed: one gradient step per env step, as in the paper
  gradient_steps: 1
  random_steps: 0           # assumed: none
  normalize_observations: false  # assumed
  observation_clip: 5.0
  noise: ou                 # thesis
  ou_theta: 0.15            # thesis
  ou_sigma: 0.2             # thesis
  ou_dt: 0.01               # assumed (baselines)
  gaussian_sigma: 0.1       # unused with ou
  param_noise_initial_stddev: 0.2  # unused with ou
  param_noise_target: 0.2
  param_noise_adoption: 1.01
  param_noise_adapt_every: 50
  param_noise_reperturb_every: 0
