// DQN's Q-network, built from the config.
#include "snake_rl/rl/dqn_model.h"

#include <cmath>
#include <string>

#include "checks.h"
#include "snake_rl/common/error.h"

namespace snake_rl::rl
{
nn::Activation dqnActivation(const DqnConfig& c)
{
  return detail::activationKey(c.activation, "relu, tanh, identity");
}

nn::InitConfig dqnInit(const DqnConfig& c)
{
  nn::InitConfig init;
  if (c.init == "orthogonal")
  {
    // SB3-style orthogonal trunk: gain sqrt(2) for relu, 1 for the Q outputs; zero biases.
    init.weights = nn::WeightInit::Orthogonal;
    init.bias = nn::BiasInit::Zero;
    init.hidden_gain = c.activation == "relu" ? std::sqrt(2.0) : 1.0;
    init.output_gain = 1.0;
  }
  else if (c.init != "fan_in_uniform")
    detail::badKey("init", "unknown '" + c.init + "' (known: fan_in_uniform, orthogonal)");
  return init;
}

nn::MlpConfig dqnNetwork(const DqnConfig& c, int obs_dim, int num_actions)
{
  nn::MlpConfig m;
  m.sizes.push_back(obs_dim);
  for (int h : c.hidden_sizes)
    m.sizes.push_back(h);
  m.sizes.push_back(num_actions);
  m.hidden = dqnActivation(c);
  m.output = nn::Activation::Identity;
  m.head = c.dueling ? nn::Head::Dueling : nn::Head::Plain;
  return m;
}

}  // namespace snake_rl::rl
