// DQN's Q-network as a DqnConfig describes it (sizes, activation, initialization, the plain or dueling head), and
// its TD targets and loss.
#pragma once

#include <Eigen/Core>

#include "snake_rl/nn/mlp.h"
#include "snake_rl/rl/dqn_config.h"
#include "snake_rl/rl/replay_buffer.h"

namespace snake_rl::rl
{
/// agent.activation as the nn layer's; ConfigError naming the key for an unknown one.
nn::Activation dqnActivation(const DqnConfig& c);

/// agent.init; ConfigError for an unknown scheme.
nn::InitConfig dqnInit(const DqnConfig& c);

/// obs -> agent.hidden_sizes... -> one Q-value per action, with the dueling head when agent.dueling is on.
nn::MlpConfig dqnNetwork(const DqnConfig& c, int obs_dim, int num_actions);

/// The TD targets of a batch: r + gamma (1 - terminated) Q_target(s', a*), where a* is the online network's
/// greedy action (Double DQN, van Hasselt et al. 2016, with `double_dqn`) or the target network's own.
/// `q_next` (num_actions x B) is a workspace. Throws ShapeError for a batch whose next_obs does not fit.
void dqnTargets(nn::Mlp<float>& online, nn::Mlp<float>& target, const Batch& batch, float gamma, bool double_dqn,
                Eigen::MatrixXf& q_next, Eigen::VectorXf& targets);

/// Workspaces of dqnLoss, reused across updates.
struct DqnLossWork
{
  Eigen::MatrixXf q_taken;     // (1 x B) Q(s, a) of the actions taken
  Eigen::MatrixXf target_row;  // (1 x B)
  Eigen::MatrixXf loss_grad;   // (1 x B) dL/dQ(s, a)
};

/// The loss of Q(s, a) of the batch's actions against `targets` (agent.loss: huber with agent.huber_delta, or
/// mse; weighted by the batch's importance weights), given q = Q(s, .) (num_actions x B). Writes dL/dQ(s, .) into
/// grad_q (num_actions x B; zero but for the actions taken) and leaves Q(s, a) in work.q_taken.
float dqnLoss(const DqnConfig& c, const Eigen::Ref<const Eigen::MatrixXf>& q, const Batch& batch,
              const Eigen::VectorXf& targets, DqnLossWork& work, Eigen::MatrixXf& grad_q);

}  // namespace snake_rl::rl
