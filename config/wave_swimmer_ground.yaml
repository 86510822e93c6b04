# The open-loop travelling-wave baseline on the ground, with config/ppo_swimmer_ground.yaml's physics:
# a_i = A sin(2 pi f t - i phi), (A, f, phi) found by the cross-entropy method, one 1000-step episode per
# candidate (25 generations of 24).
# Amplitudes above 1 are clipped to the effort limit, so the search can reach saturated (square-ish) waves.
algorithm: wave
env: swimmer
trainer:
  total_steps: 600000
  eval_every: 0
  eval_episodes: 10
  checkpoint_every: 100000   # checkpoints/step_N.ckpt, the newest 3 kept (trainer.keep_checkpoints)
env_options:
  medium: ground
  ground_friction_axial: 0.03
  ground_friction_lateral: 0.3
  integrator: Euler
  timestep: 0.001
  frame_skip: 40
agent:
  control_period: 0.04
  population: 24
  elites: 6
  amplitude_low: 0.0
  amplitude_high: 3.0
