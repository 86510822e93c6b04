# PPO on Pendulum (v1 dynamics, 200-step episodes): our defaults. A short horizon (gamma 0.9) and larger
# steps than on the swimmer; the pendulum has no physics cost, so these runs are cheap.
algorithm: ppo
env: pendulum
trainer:
  total_steps: 200000
  eval_every: 10000
  eval_episodes: 10
  checkpoint_every: 100000   # checkpoints/step_N.ckpt, the newest 3 kept (trainer.keep_checkpoints)
env_options: {}
agent:
  actor_hidden_sizes: [64, 64]
  critic_hidden_sizes: [64, 64]
  activation: tanh
  init: orthogonal
  log_std_init: 0.0
  n_steps: 1024
  rollout_episodes: 0
  lr_actor: 0.001
  lr_critic: 0.001
  anneal_lr: false
  anneal_steps: 200000
  adam_epsilon: 0.00001
  n_epochs: 10
  minibatch_size: 64
  gamma: 0.9
  gae_lambda: 0.95
  clip_range: 0.2
  clip_range_vf: 0.0
  ent_coef: 0.0
  max_grad_norm: 0.5
  target_kl: 0.0
  normalize_advantage: true
  normalize_observations: true
  obs_clip: 10.0
  normalize_reward: true
  reward_clip: 10.0
  std_mode: learned
  fixed_std: 1.0
  uniform_std_low: 0.5
  uniform_std_high: 1.5
  normal_std_mean: 1.0
  normal_std_stddev: 0.5
  normal_std_min: 0.05
