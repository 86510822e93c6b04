# DQN with all three extensions on Pendulum (200-step episodes, truncation only) through the action
# discretization wrapper: our tuned defaults, the CartPole settings. Seeds 1-5 reach a mean of -200 over the
# first 100-episode window ending at episodes 106-115 (the thesis's DQN failed on Pendulum).
algorithm: dqn
env: pendulum
trainer:
  total_steps: 40000
  eval_every: 5000
  eval_episodes: 10
  checkpoint_every: 100000   # checkpoints/step_N.ckpt, the newest 3 kept (trainer.keep_checkpoints)
env_options:
  discretize_bins: 11      # torques -2, -1.6, ..., 2
  max_episode_steps: -1    # Pendulum's own 200
agent:
  hidden_sizes: [64, 64]
  activation: relu
  init: fan_in_uniform
  learning_rate: 0.001
  adam_epsilon: 1.0e-8
  loss: mse
  huber_delta: 1.0
  max_grad_norm: 10.0
  gamma: 0.99
  buffer_size: 50000
  learning_starts: 300
  batch_size: 64
  train_frequency: 1
  gradient_steps: 1
  target_update_interval: 100
  tau: 1.0
  epsilon_start: 1.0
  epsilon_end: 0.01
  epsilon_decay_steps: 2000
  double_dqn: true
  dueling: true
  prioritized: true
  prioritized_alpha: 0.6
  prioritized_beta0: 0.4
  prioritized_beta_steps: 40000
  prioritized_epsilon: 1.0e-6
