# The sim node's goal task params (~params; sim.launch task:=goal loads it): the task fields of
# config/ppo_swimmer_goal.yaml and config/steer_wave_swimmer_goal.yaml that differ from the defaults, which the
# learner checks against the sim.
goal_radius: 0.5
goal_distance_min: 1.5
goal_distance_max: 6.0
goal_observe_distance_max: 6.0
goal_phase_hz: 0.7
