# PPO crawling on the ground: the swimmer's URDF on a plane under gravity, with anisotropic Coulomb friction
# (0.03 along each link, 0.3 across it: lateral undulation needs more grip across than along). The contacts need
# a short physics step: Euler at 1 ms, 40 steps per control period (the fluid's 0.04 s). The reward is gym's:
# forward speed of the head minus the control cost. Other robots: --env urdf/snake5.urdf (any URDF path).
algorithm: ppo
env: swimmer
trainer:
  total_steps: 1000000
  eval_every: 50000
  eval_episodes: 10
  num_envs: 2
  threads: 0
  checkpoint_every: 100000
env_options:
  medium: ground
  ground_friction_axial: 0.03
  ground_friction_lateral: 0.3
  integrator: Euler
  timestep: 0.001
  frame_skip: 40
agent:
  actor_hidden_sizes: [64, 64]
  critic_hidden_sizes: [64, 64]
  activation: tanh
  init: orthogonal
  log_std_init: 0.0
  n_steps: 2048
  lr_actor: 0.0003
  lr_critic: 0.0003
  n_epochs: 10
  minibatch_size: 64
  gamma: 0.9999
  gae_lambda: 0.99
  clip_range: 0.2
  max_grad_norm: 0.5
  normalize_advantage: true
  normalize_observations: true
  obs_clip: 10.0
  normalize_reward: true
  reward_clip: 10.0
  ent_coef: 0.003        # as in the fluid: with 0, 2 of 4 swimmer3 seeds settled on a slow stroke (0.38 m/s);
                         # with 0.003 all 5 reach 1.07-1.16 m/s (docs/RESULTS.md)
  std_mode: learned
