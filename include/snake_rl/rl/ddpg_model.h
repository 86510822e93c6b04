// DDPG's networks as a DdpgConfig describes them (a tanh actor, a critic whose action joins at its second layer,
// the paper's small uniform init of both final layers) and the losses of its update (TD3's options included).
#pragma once

#include <Eigen/Core>

#include "snake_rl/common/random.h"
#include "snake_rl/nn/adam.h"
#include "snake_rl/nn/dense.h"
#include "snake_rl/nn/mlp.h"
#include "snake_rl/rl/ddpg_config.h"

namespace snake_rl::rl
{
/// obs -> agent.actor_hidden... -> act, `hidden` activations, a tanh output (scaled to the action box by the agent).
nn::MlpConfig ddpgActorNetwork(const DdpgConfig& c, int obs_dim, int act_dim, nn::Activation hidden);

/// obs -> agent.critic_hidden... -> 1, the action entering at the second layer ("actions were not included until
/// the 2nd hidden layer of Q"), an identity output.
nn::MlpConfig ddpgCriticNetwork(const DdpgConfig& c, int obs_dim, int act_dim, nn::Activation hidden);

/// The paper's final-layer init: weights and biases in U(-x, x), so the initial policy and Q are near zero.
void initDdpgFinalLayer(nn::Dense<float>& layer, double x, Rng& rng);

// ---- losses: what an update computes, given the networks (the agent holds them, normalizes the batch and
// decides which critics run, on which threads) ----

/// TD3's target policy smoothing: each entry of the target actions a' (act_dim x B, in [-1, 1]) plus noise
/// clamp(sigma N(0, 1), -clip, clip), clamped back to [-1, 1]. Draws act_dim x B normals from `rng` in column
/// order.
void smoothTargetActions(Eigen::MatrixXf& next_actions, double sigma, double clip, Rng& rng);

/// The critic's targets (1 x B): reward_scale r + gamma (1 - terminated) Q'(s', a'), given q_next = Q'(s', a')
/// (1 x B; with twin critics the smaller of the two). Truncation still bootstraps: only a terminal state has no
/// future value.
void ddpgCriticTargets(const Eigen::VectorXf& rewards, const Eigen::VectorXf& terminated,
                       const Eigen::Ref<const Eigen::MatrixXf>& q_next, double reward_scale, double gamma,
                       Eigen::MatrixXf& targets);

/// One gradient step of `critic` (Adam `adam`) on the mean squared error of Q(obs_n, actions) to `targets`,
/// plus agent.critic_weight_decay times the L2 gradient of its weights, clipped to agent.max_grad_norm. Returns
/// the loss (without the L2 term); `mean_q` (may be null) gets the batch's mean Q. `q_grad`: workspace.
double ddpgCriticStep(const DdpgConfig& c, nn::Mlp<float>& critic, nn::Adam<float>& adam,
                      const Eigen::Ref<const Eigen::MatrixXf>& obs_n, const Eigen::Ref<const Eigen::MatrixXf>& actions,
                      const Eigen::MatrixXf& targets, double* mean_q, Eigen::MatrixXf& q_grad);

/// The actor's loss -mean Q(s, mu(s)) on obs_n, with its gradient in the actor's parameter gradients (zeroed
/// first): the critic passes dQ/da back (its own parameter gradients untouched) and the actor takes it on.
/// Afterwards actor.output() holds mu(s) and critic.sideInputGrad() d(-mean Q)/da. `q_grad`: workspace.
double ddpgActorLossAndGrad(nn::Mlp<float>& actor, nn::Mlp<float>& critic,
                            const Eigen::Ref<const Eigen::MatrixXf>& obs_n, Eigen::MatrixXf& q_grad);

}  // namespace snake_rl::rl
