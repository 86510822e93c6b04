algorithm: ppo
env: pendulum
agent: {n_steps: 64, minibatch_size: 16}
#set agent.actor_hidden_sizes=[4]
#set agent.critic_hidden_sizes=[4, 4]
#set agent.std_mode=normal
