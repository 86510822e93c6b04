# DDPG on the 3-link swimmer: our tuned defaults (the CLI's default for `--algorithm ddpg --env swimmer`).
# Keys of `agent` are DdpgConfig's (include/snake_rl/rl/ddpg_agent.h), one for one.
# Short runs only (500k steps, seeds 1-3, test/unit/ddpg/ddpg_learning_test.cpp with SNAKE_RL_DDPG_CONFIG):
# evaluations of 347 and 331 at 500k steps on seeds 1 and 2 (the thesis's DDPG settled near 120 after 1500
# episodes); seed 3 peaked at 278 and fell back to about 0 by 500k: DDPG on the swimmer is not stable, keep
# the best checkpoint. Other settings (seed 1 / seed 2, best evaluation): gamma 0.9999, tau 0.005: below 100 in
# 300k steps; gamma 0.9999, tau 0.001: 332 / 67; gamma 0.999, tau 0.005: 332 / 73. Only gamma 0.999 with
# tau 0.001 found the gait on both.
algorithm: ddpg
env: swimmer
trainer:
  total_steps: 1000000
  eval_every: 50000
  eval_episodes: 5
env_options: {}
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
  twin_critics: false
  policy_delay: 1
  target_noise: 0.0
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
