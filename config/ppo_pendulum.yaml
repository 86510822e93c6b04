# PPO on Pendulum (v1 dynamics, 200-step episodes): our defaults. A short horizon (gamma 0.9); the pendulum
# has no physics cost, so these runs are cheap (about 5 s for 300k steps on one core).
# 100-episode evaluations of final.ckpt at 300k steps, seeds 1-10: -163 to -176 on the avx512 path (the avx2
# path gave the same figures), -168 to -219 on the generic one (medians -168 / -172). With step size 1e-3 and
# 1024-step rollouts the policy kept moving after it had swung up, and seeds 1-5 ended at -176 to -427
# (medians -216 / -308): 3e-4 over 2048 steps per update holds it. docs/RESULTS.md has the table.
algorithm: ppo
env: pendulum
trainer:
  total_steps: 300000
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
  n_steps: 2048
  rollout_episodes: 0
  lr_actor: 0.0003
  lr_critic: 0.0003
  anneal_lr: false
  anneal_steps: 300000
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
