// DDPG's networks, built from the config, and the losses of its update.
#include "snake_rl/rl/ddpg_model.h"

#include <algorithm>
#include <string>

#include "snake_rl/common/error.h"
#include "snake_rl/nn/loss.h"
#include "snake_rl/nn/parameters.h"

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

void smoothTargetActions(Eigen::MatrixXf& next_actions, double sigma, double clip, Rng& rng)
{
  for (Eigen::Index j = 0; j < next_actions.cols(); ++j)
    for (Eigen::Index i = 0; i < next_actions.rows(); ++i)
    {
      const double eps = std::clamp(sigma * normal(rng), -clip, clip);
      next_actions(i, j) = static_cast<float>(std::clamp(static_cast<double>(next_actions(i, j)) + eps, -1.0, 1.0));
    }
}

void ddpgCriticTargets(const Eigen::VectorXf& rewards, const Eigen::VectorXf& terminated,
                       const Eigen::Ref<const Eigen::MatrixXf>& q_next, double reward_scale, double gamma,
                       Eigen::MatrixXf& targets)
{
  const Eigen::Index b = rewards.size();
  if (terminated.size() != b || q_next.rows() != 1 || q_next.cols() != b)
    throw ShapeError("ddpgCriticTargets: " + std::to_string(b) + " rewards, " + std::to_string(terminated.size()) +
                     " terminated flags and Q' of " + std::to_string(q_next.rows()) + "x" +
                     std::to_string(q_next.cols()));
  targets.resize(1, b);
  const auto scale = static_cast<float>(reward_scale);
  const auto g = static_cast<float>(gamma);
  for (Eigen::Index j = 0; j < b; ++j)
    targets(0, j) = scale * rewards(j) + g * (1.0f - terminated(j)) * q_next(0, j);
}

double ddpgCriticStep(const DdpgConfig& c, nn::Mlp<float>& critic, nn::Adam<float>& adam,
                      const Eigen::Ref<const Eigen::MatrixXf>& obs_n, const Eigen::Ref<const Eigen::MatrixXf>& actions,
                      const Eigen::MatrixXf& targets, double* mean_q, Eigen::MatrixXf& q_grad)
{
  critic.zeroGrad();
  const auto q = critic.forward(obs_n, actions);
  if (mean_q != nullptr)
    *mean_q = q.cast<double>().mean();
  const double loss = nn::mseLoss<float>(q, targets, q_grad);
  critic.backward(q_grad, nn::Grads::Params);
  if (c.critic_weight_decay > 0.0)
  {
    const auto wd = static_cast<float>(c.critic_weight_decay);
    for (nn::Index k = 0; k < critic.numLayers(); ++k)
    {
      nn::Dense<float>& layer = critic.layer(k);
      layer.weightGrad() += wd * layer.weight();
    }
  }
  if (c.max_grad_norm > 0.0)
    nn::clipGradNorm(critic.grads(), static_cast<float>(c.max_grad_norm));
  adam.step(critic);
  return loss;
}

double ddpgActorLossAndGrad(nn::Mlp<float>& actor, nn::Mlp<float>& critic,
                            const Eigen::Ref<const Eigen::MatrixXf>& obs_n, Eigen::MatrixXf& q_grad)
{
  const Eigen::Index b = obs_n.cols();
  actor.zeroGrad();
  const auto mu = actor.forward(obs_n);
  const auto q = critic.forward(obs_n, mu);
  const double loss = -q.cast<double>().mean();
  // d(-mean Q)/dQ_j = -1/B
  q_grad.setConstant(1, b, -1.0f / static_cast<float>(b));
  critic.backward(q_grad, nn::Grads::Input);
  actor.backward(critic.sideInputGrad(), nn::Grads::Params);
  return loss;
}

}  // namespace snake_rl::rl
