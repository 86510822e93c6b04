# PPO crawling on the ground with position servos (env_options.actuation, as in config/ppo_swimmer_servo.yaml).
# The ground is config/ppo_swimmer_ground.yaml's: the swimmer's URDF on a plane under gravity, with anisotropic
# Coulomb friction (0.03 along each link, 0.3 across it). The contacts need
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
  actuation: position
  servo_kp: 1000.0
  servo_kd: 100.0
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
  ent_coef: 0.003        # as config/ppo_swimmer_ground.yaml (docs/RESULTS.md, "On the ground, and with servos")
  std_mode: learned
