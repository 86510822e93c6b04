// DDPG's networks, built from the config.
#include "snake_rl/rl/ddpg_model.h"

namespace snake_rl::rl
{
nn::MlpConfig ddpgActorNetwork(const DdpgConfig& c, int obs_dim, int act_dim, nn::Activation hidden)
{
  nn::MlpConfig m;
  m.sizes.push_back(obs_dim);
  for (int w : c.actor_hidden)
    m.sizes.push_back(w);
  m.sizes.push_back(act_dim);
  m.hidden = hidden;
  m.output = nn::Activation::Tanh;
  return m;
}

nn::MlpConfig ddpgCriticNetwork(const DdpgConfig& c, int obs_dim, int act_dim, nn::Activation hidden)
{
  nn::MlpConfig m;
  m.sizes.push_back(obs_dim);
  for (int w : c.critic_hidden)
    m.sizes.push_back(w);
  m.sizes.push_back(1);
  m.hidden = hidden;
  m.output = nn::Activation::Identity;
  m.side_input_dim = act_dim;
  m.side_input_layer = 1;
  return m;
}

void initDdpgFinalLayer(nn::Dense<float>& layer, double x, Rng& rng)
{
  auto w = layer.weight();
  for (Eigen::Index j = 0; j < w.cols(); ++j)
    for (Eigen::Index i = 0; i < w.rows(); ++i)
      w(i, j) = static_cast<float>(uniform(rng, -x, x));
  auto b = layer.bias();
  for (Eigen::Index i = 0; i < b.size(); ++i)
    b(i) = static_cast<float>(uniform(rng, -x, x));
}

}  // namespace snake_rl::rl
