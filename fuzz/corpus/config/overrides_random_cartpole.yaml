# Lines "#set KEY=VALUE" are --set overrides in config_fuzzer.
algorithm: random
env: cartpole
#set trainer.num_envs=2
#set env_options.max_episode_steps=50
