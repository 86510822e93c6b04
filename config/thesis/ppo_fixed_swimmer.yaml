# The thesis's PPO on the swimmer with std_mode fixed; everything else as config/thesis/ppo_swimmer.yaml.
# std fixed at fixed_std (not trained): the thesis's fixed-std variant; the value 1 is the centre of the uniform range.
algorithm: ppo
env: swimmer
trainer:
  total_steps: 0
  total_episodes: 1500
  eval_every: 50000
  eval_episodes: 10
env_options: {}
agent:
  actor_hidden_sizes: [100, 100]
  critic_hidden_sizes: [100, 100]
  activation: tanh
  init: orthogonal
  log_std_init: 0.0
  n_steps: 5000          # room for the 5 trajectories of 1000 steps
  rollout_episodes: 5
  lr_actor: 0.00025
  lr_critic: 0.0025
  anneal_lr: false
  anneal_steps: 1500000
  adam_epsilon: 0.00001
  n_epochs: 10
  minibatch_size: 64
  gamma: 1.0
  gae_lambda: 0.98
  clip_range: 0.2
  clip_range_vf: 0.0
  ent_coef: 0.0
  max_grad_norm: 0.5
  target_kl: 0.0
  normalize_advantage: true
  normalize_observations: false
  obs_clip: 10.0
  normalize_reward: false
  reward_clip: 10.0
  std_mode: fixed
  fixed_std: 1.0
  uniform_std_low: 0.5
  uniform_std_high: 1.5
  normal_std_mean: 1.0
  normal_std_stddev: 0.5
  normal_std_min: 0.05
  adaptive_move_target: 0.05
  adaptive_std_rate: 1.05
  adaptive_std_min: 0.05
  adaptive_std_max: 2.0
  morph_drive: adaptive
  morph_std: 0.2
  morph_move_target: 0.02
  morph_weight_init: 0.2
  morph_weight_final: 0.0
  morph_weight_min: 0.01
  morph_weight_max: 0.9
  morph_rate: 1.1
