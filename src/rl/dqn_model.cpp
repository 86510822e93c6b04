// DQN's Q-network, built from the config.
#include "snake_rl/rl/dqn_model.h"

#include <cmath>
#include <string>

#include "checks.h"
#include "snake_rl/common/error.h"
#include "snake_rl/nn/loss.h"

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

void dqnTargets(nn::Mlp<float>& online, nn::Mlp<float>& target, const Batch& batch, float gamma, bool double_dqn,
                Eigen::MatrixXf& q_next, Eigen::VectorXf& targets)
{
  const Eigen::Index b = static_cast<Eigen::Index>(batch.size());
  const Eigen::Index obs_dim = target.inputDim();
  if (batch.next_obs.rows() != obs_dim || batch.next_obs.cols() != b || batch.rewards.size() != b ||
      batch.terminated.size() != b)
    throw ShapeError("dqnTargets: batch of " + std::to_string(b) + " with next_obs " +
                     std::to_string(batch.next_obs.rows()) + "x" + std::to_string(batch.next_obs.cols()) +
                     ", expected " + std::to_string(obs_dim) + " rows");
  targets.resize(b);
  q_next = target.forward(batch.next_obs);  // (n x B); copied: the view dies with the next forward
  if (double_dqn)
  {
    // The online network picks the action, the target network values it.
    const auto q_online = online.forward(batch.next_obs);
    for (Eigen::Index j = 0; j < b; ++j)
    {
      Eigen::Index best = 0;
      q_online.col(j).maxCoeff(&best);
      targets(j) = batch.rewards(j) + gamma * (1.0f - batch.terminated(j)) * q_next(best, j);
    }
  }
  else
  {
    for (Eigen::Index j = 0; j < b; ++j)
      targets(j) = batch.rewards(j) + gamma * (1.0f - batch.terminated(j)) * q_next.col(j).maxCoeff();
  }
}

float dqnLoss(const DqnConfig& c, const Eigen::Ref<const Eigen::MatrixXf>& q, const Batch& batch,
              const Eigen::VectorXf& targets, DqnLossWork& work, Eigen::MatrixXf& grad_q)
{
  const Eigen::Index b = q.cols();
  if (batch.actions.cols() != b || targets.size() != b)
    throw ShapeError("dqnLoss: " + std::to_string(b) + " Q columns for a batch of " +
                     std::to_string(batch.actions.cols()) + " actions and " + std::to_string(targets.size()) +
                     " targets");
  // Q(s, a) of the actions taken; only those entries get a gradient.
  work.q_taken.resize(1, b);
  work.target_row.resize(1, b);
  grad_q.setZero(q.rows(), b);
  for (Eigen::Index j = 0; j < b; ++j)
  {
    work.q_taken(0, j) = q(static_cast<Eigen::Index>(batch.actions(0, j)), j);
    work.target_row(0, j) = targets(j);
  }
  const float loss = c.loss == "huber"
                         ? nn::huberLoss<float>(work.q_taken, work.target_row, static_cast<float>(c.huber_delta),
                                                batch.weights, work.loss_grad)
                         : nn::mseLoss<float>(work.q_taken, work.target_row, batch.weights, work.loss_grad);
  for (Eigen::Index j = 0; j < b; ++j)
    grad_q(static_cast<Eigen::Index>(batch.actions(0, j)), j) = work.loss_grad(0, j);
  return loss;
}

}  // namespace snake_rl::rl
