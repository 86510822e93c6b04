# The thesis's DQN (with extensions) on Pendulum, through the action discretization wrapper, with the
# CartPole hyperparameters of the thesis (layers 20, 20; batch 20; target update every 50 steps;
# lr 0.00025; gamma 0.9; epsilon 0.1 constant). The thesis reports that DQN failed on Pendulum.
# Keys the thesis does not state keep the values marked "assumed".
algorithm: dqn
env: pendulum
trainer:
  total_steps: 100000
  eval_every: 10000
  eval_episodes: 10
env_options:
  discretize_bins: 11             # assumed: torques -2, -1.6, ..., 2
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
  double_dqn: true
  dueling: true
  prioritized: true
  prioritized_alpha: 0.6          # assumed (Schaul et al.)
  prioritized_beta0: 0.4          # assumed (Schaul et al.)
  prioritized_beta_steps: 100000  # assumed: the whole run
