# PPO on the 3-link swimmer, goal task: swim to targets in the world (env/goal_task.h).
# train --algorithm ppo --env swimmer --config config/ppo_swimmer_goal.yaml
# evaluate --checkpoint RUN/checkpoints/final.ckpt --episodes 100 --set env_options.goal_count=1   # one target each
algorithm: ppo
env: swimmer
trainer:
  total_steps: 3000000
  eval_every: 100000
  eval_episodes: 10
  num_envs: 2
  threads: 0
  checkpoint_every: 100000   # checkpoints/step_N.ckpt, the newest 3 kept (trainer.keep_checkpoints)
env_options:
  max_episode_steps: 2000  # 80 s: time to reach several targets, and a U-turn's worth of slack for each
  task: goal
  goal_radius: 0.5
  goal_distance_min: 1.5
  goal_distance_max: 6.0
  goal_observe_distance_max: 6.0  # farther targets are observed as 6 m away: the policy swims at them as at the farthest
                                  # it trained on (uncapped, 6-15 m targets: success 0.24-1.00 over 5 seeds; capped 0.98 median)
  goal_phase_hz: 0.7  # a clock in the observation (about the stroke's rate): without it the deterministic policy can
                      # settle into a still posture (swimmer3 seed 4: 0.42 of near targets; with it 1.00, every seed)
agent:
  actor_hidden_sizes: [64, 64]
  critic_hidden_sizes: [64, 64]
  activation: tanh
  init: orthogonal
  log_std_init: 0.0
  n_steps: 2048          # the rollout over both envs: 1024 steps each
  rollout_episodes: 0
  lr_actor: 0.0001       # with 3e-4 the runs peaked early and fell back (success 0.31-0.75 over 5 seeds)
  lr_critic: 0.0001
  anneal_lr: true        # to 0 at anneal_steps
  anneal_steps: 3000000
  adam_epsilon: 0.00001
  n_epochs: 10
  minibatch_size: 64
  gamma: 0.999            # with 0.99 or 0.995 every run stalls at a slow gait (success 0.3-0.5)
  gae_lambda: 0.99
  clip_range: 0.2
  clip_range_vf: 0.0
  ent_coef: 0.0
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
