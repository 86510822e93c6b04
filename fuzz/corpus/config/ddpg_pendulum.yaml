# DDPG on Pendulum (200-step episodes): our tuned defaults, equal to DdpgConfig's defaults (the CLI's default
# for `--algorithm ddpg --env pendulum`). Keys of `agent` are DdpgConfig's (include/snake_rl/rl/ddpg_agent.h),
# one for one. Target: -200 within 100 episodes. Seeds 1-20 all reach -200, the median at
# episode 30, the slowest at 50; final evaluations -100 to -164 (test/unit/ddpg/ddpg_learning_test.cpp with
# SNAKE_RL_DDPG_SEEDS and SNAKE_RL_DDPG_FULL=1).
# What mattered: the failure mode is an actor that saturates at a constant torque within its first ~1000
# gradient steps (tanh' = 0 there, so it never comes back) and never learns the swing-up. 64-64 networks with
# an actor lr of 1e-3 failed on 4 of 10 seeds, 128-128 on 1 of 10; the paper's actor lr of 1e-4 (a tenth of
# the critic's) fixed that: 20 of 20.
algorithm: ddpg
env: pendulum
trainer:
  total_steps: 20000      # 100 episodes
  eval_every: 2000        # every 10 episodes
  eval_episodes: 10
  checkpoint_every: 250000   # checkpoints/step_N.ckpt (with the 1M replay buffer: about 160 MB each), the newest 3 kept
env_options: {}
agent:
  actor_hidden: [128, 128]
  critic_hidden: [128, 128]
  activation: relu
  final_layer_init: 0.003   # the paper
  actor_lr: 0.0001          # the paper; 1e-3 let the actor saturate before the critic was any good
  critic_lr: 0.001
  gamma: 0.99
  tau: 0.005
  critic_weight_decay: 0.0
  max_grad_norm: 0.0
  reward_scale: 1.0
  twin_critics: false       # TD3's fixes, off: plain DDPG solves the pendulum
  policy_delay: 1
  target_noise: 0.0
  target_noise_clip: 0.5
  buffer_size: 1000000
  learning_starts: 1000
  batch_size: 128
  train_frequency: 1
  gradient_steps: 1
  random_steps: 1000        # 5 episodes of uniform torques fill the replay with swings of every size
  normalize_observations: false
  observation_clip: 5.0
  noise: ou
  ou_theta: 0.15            # the paper
  ou_sigma: 0.2             # the paper
  ou_dt: 0.01               # baselines
  gaussian_sigma: 0.1
  param_noise_initial_stddev: 0.1
  param_noise_target: 0.2
  param_noise_adoption: 1.01
  param_noise_adapt_every: 50
  param_noise_reperturb_every: 0
