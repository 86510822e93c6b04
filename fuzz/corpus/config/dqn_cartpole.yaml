# DQN with all three extensions on CartPole-v0: our tuned defaults (target: solve within
# 300 episodes, gym's criterion of a 195 mean over 100 consecutive training episodes). Seeds 1-20: 19 solved,
# median at episode 211 (test/unit/dqn/dqn_learning_test.cpp, DISABLED_SeedSweep).
algorithm: dqn
env: cartpole
trainer:
  total_steps: 50000
  eval_every: 5000
  eval_episodes: 10
  checkpoint_every: 100000   # checkpoints/step_N.ckpt, the newest 3 kept (trainer.keep_checkpoints)
env_options:
  max_episode_steps: -1      # CartPole-v0's own 200
agent:
  hidden_sizes: [64, 64]
  activation: relu
  init: fan_in_uniform
  learning_rate: 0.001
  adam_epsilon: 1.0e-8
  loss: mse                    # Huber (delta 1) caps the large errors of the rare failure transitions:
                               # 2 of 5 seeds solved within 400 episodes with it, 5 of 5 with MSE
  huber_delta: 1.0
  max_grad_norm: 10.0
  gamma: 0.99
  buffer_size: 50000
  learning_starts: 300
  batch_size: 64
  train_frequency: 1
  gradient_steps: 1
  target_update_interval: 100  # each copy is about one value backup: at 500 Q was still half-grown after 40k steps
  tau: 1.0
  epsilon_start: 1.0
  epsilon_end: 0.01
  epsilon_decay_steps: 2000     # exploration ends after ~60 episodes; the 100-episode window needs the rest
  double_dqn: true
  dueling: true
  prioritized: true
  prioritized_alpha: 0.6
  prioritized_beta0: 0.4
  prioritized_beta_steps: 50000
  prioritized_epsilon: 1.0e-6
