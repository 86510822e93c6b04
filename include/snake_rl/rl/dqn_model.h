// DQN's Q-network as a DqnConfig describes it: sizes, activation, initialization and the plain or dueling head.
#pragma once

#include "snake_rl/nn/mlp.h"
#include "snake_rl/rl/dqn_config.h"

namespace snake_rl::rl
{
/// agent.activation as the nn layer's; ConfigError naming the key for an unknown one.
nn::Activation dqnActivation(const DqnConfig& c);

/// agent.init; ConfigError for an unknown scheme.
nn::InitConfig dqnInit(const DqnConfig& c);

/// obs -> agent.hidden_sizes... -> one Q-value per action, with the dueling head when agent.dueling is on.
nn::MlpConfig dqnNetwork(const DqnConfig& c, int obs_dim, int num_actions);

}  // namespace snake_rl::rl
