# The sim node's ground physics (~params; sim.launch medium:=ground loads it): the env_options of
# config/ppo_swimmer_ground.yaml and config/wave_swimmer_ground.yaml, which the learner checks against the sim.
medium: ground
ground_friction_axial: 0.03
ground_friction_lateral: 0.3
integrator: Euler
timestep: 0.001
frame_skip: 40
