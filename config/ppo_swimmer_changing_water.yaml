# PPO on the 3-link swimmer in changing water: each episode draws its fluid (viscosity 0.25x to 4x, density
# 0.5x to 2x the nominal 0.1 and 4000, log-uniform), and the policy sees its last 2 observations and actions, so
# it can tell the water from how the body answers. The critic also sees the fluid itself (privileged_fluid: an
# asymmetric actor-critic; the actor never does, so the deployed policy needs no fluid sensor). Otherwise
# config/ppo_swimmer.yaml. docs/TASKS.md has the keys; docs/RESULTS.md, "A policy for changing water", the results.
# Keys of `agent` are PpoConfig's (include/snake_rl/rl/ppo_agent.h), one for one.
algorithm: ppo
env: swimmer
trainer:
  total_steps: 2000000
  eval_every: 50000
  eval_episodes: 10
  num_envs: 2            # two swimmers stepped together on two threads: both cores, the same numbers on one
  threads: 0             # one per env, up to the cores (results do not depend on it)
  checkpoint_every: 100000   # checkpoints/step_N.ckpt, the newest 3 kept (trainer.keep_checkpoints)
env_options:
  dr_viscosity_min: 0.25
  dr_viscosity_max: 4.0
  dr_density_min: 0.5
  dr_density_max: 2.0
  history: 2
  privileged_fluid: true # the critic sees the fluid, the actor does not (docs/TASKS.md)
agent:
  actor_hidden_sizes: [64, 64]
  critic_hidden_sizes: [64, 64]
  activation: tanh
  init: orthogonal
  log_std_init: 0.0
  n_steps: 2048          # the rollout over both envs: 1024 steps each
  rollout_episodes: 0
  lr_actor: 0.0003
  lr_critic: 0.0003
  anneal_lr: false
  anneal_steps: 2000000
  adam_epsilon: 0.00001
  n_epochs: 10
  minibatch_size: 64
  gamma: 0.9999          # the swimmer's reward is a velocity: only a long horizon sees the gait pay off
  gae_lambda: 0.99       # long credit assignment: with 0.95 every seed stalls at the 150 gait
  clip_range: 0.2
  clip_range_vf: 0.0
  ent_coef: 0.003        # as config/ppo_swimmer.yaml (docs/RESULTS.md, "A policy for changing water")
  max_grad_norm: 0.5
  target_kl: 0.0
  normalize_advantage: true
  normalize_observations: true
  obs_clip: 10.0
  normalize_reward: true # lets the critic track the large discounted returns; the std then narrows late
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
