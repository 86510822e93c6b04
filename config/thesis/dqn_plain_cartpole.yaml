# The thesis's plain DQN (no double DQN, no dueling head, uniform replay) on CartPole-v0
# (the thesis's hyperparameter table): layers 20, 20; batch 20; target update every 50 steps; lr 0.00025; gamma 0.9;
# epsilon 0.1 constant. The thesis reports solving in about 700 episodes (with extensions: about 400).
# Keys the thesis does not state keep the values marked "assumed" (a keras-rl-like setup: MSE loss, no
# gradient clipping, learning as soon as one batch is stored).
algorithm: dqn
env: cartpole
trainer:
  total_steps: 200000
  eval_every: 10000
  eval_episodes: 10
agent:
  hidden_sizes: [20, 20]          # thesis
  activation: relu                # assumed
  learning_rate: 0.00025          # thesis
  loss: mse                       # assumed
  max_grad_norm: 0.0              # assumed: off
  gamma: 0.9                      # thesis
  buffer_size: 50000              # assumed
  learning_starts: 20             # assumed: one batch
  batch_size: 20                  # thesis
  train_frequency: 1              # assumed
  gradient_steps: 1               # assumed
  target_update_interval: 50      # thesis
  tau: 1.0                        # hard copy
  epsilon_start: 0.1              # thesis: constant 0.1
  epsilon_end: 0.1
  epsilon_decay_steps: 0
  double_dqn: false
  dueling: false
  prioritized: false
