# The sim node's domain randomization (~params; train.launch sim_params:=...): the env_options of
# config/ppo_swimmer_changing_water.yaml that the sim simulates (the history is the learner's), which the
# learner checks against the sim. privileged_fluid: the sim's observations end in the fluid, for the critic.
dr_viscosity_min: 0.25
dr_viscosity_max: 4.0
dr_density_min: 0.5
dr_density_max: 2.0
privileged_fluid: true
